# Control laws and the disturbance observer: Eigen only.
add_library(amsim_control STATIC
  anftsmc.cpp
  nftsmc.cpp
  smc.cpp
  observer.cpp
  controller.cpp)
target_include_directories(amsim_control PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amsim_control PUBLIC amsim_core Eigen3::Eigen)
