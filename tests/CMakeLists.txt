find_package(GTest REQUIRED)
# Debian's mujoco::mujoco target names an include directory that its package does not
# ship (libqhull_r), so link the library directly.
find_library(MUJOCO_LIBRARY NAMES mujoco REQUIRED)
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)

add_library(amsim_test_support STATIC support/mujoco_oracle.cpp)
target_include_directories(amsim_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(amsim_test_support PRIVATE ${MUJOCO_INCLUDE_DIR})
target_link_libraries(amsim_test_support PUBLIC amsim_sim ${MUJOCO_LIBRARY})

include(GoogleTest)
function(amsim_unit_test name)
  add_executable(${name} ${name}.cpp ${ARGN})
  target_link_libraries(${name} PRIVATE amsim_test_support GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

amsim_unit_test(test_model)
amsim_unit_test(test_controllers)
amsim_unit_test(test_observer)
amsim_unit_test(test_integrator)
amsim_unit_test(test_metrics)
amsim_unit_test(test_simulation)
add_subdirectory(server)
add_subdirectory(browser)
