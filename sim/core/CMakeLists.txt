# What every layer shares: coordinate types, the small SPD solver and the error shape.
# Header-only, Eigen only.
add_library(amsim_core INTERFACE)
target_include_directories(amsim_core INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(amsim_core INTERFACE Eigen3::Eigen)
