find_package(GTest REQUIRED)
# Debian's mujoco::mujoco target names an include directory that its package does not
# ship (libqhull_r), so link the library directly.
find_library(MUJOCO_LIBRARY NAMES mujoco REQUIRED)
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)

# Header-only helpers every test may use (random states, temporary directories).
add_library(amsim_test_support INTERFACE)
target_include_directories(amsim_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(amsim_test_support INTERFACE amsim_sim)
# The MuJoCo model of the same vehicle: only the model oracle tests link it.
add_library(amsim_mujoco_oracle STATIC support/mujoco_oracle.cpp)
target_include_directories(amsim_mujoco_oracle PRIVATE ${MUJOCO_INCLUDE_DIR})
target_link_libraries(amsim_mujoco_oracle PUBLIC amsim_test_support ${MUJOCO_LIBRARY})

# Counts heap allocations (replaces operator new and malloc in the binary that links it),
# for the tests that prove a hot path allocates nothing.
add_library(amsim_allocation_counter OBJECT support/allocation_counter.cpp)
target_include_directories(amsim_allocation_counter PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# Every test carries one of two labels: `unit` (a function or class in process, seconds in
# all: `ctest -L unit`) or `e2e` (the built binary, a server, DDS, a browser, containers,
# the fuzzer: `ctest -L e2e`). The script tests add a subsystem label (server, dds, ...).
include(GoogleTest)
# A GoogleTest executable of unit tests. (Only the one label: CMake 3.25's discovered tests
# take no list-valued property, so the subsystem labels stay with the script tests.)
function(amsim_unit_test name)
  add_executable(${name} ${name}.cpp ${ARGN})
  target_link_libraries(${name} PRIVATE amsim_test_support GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endfunction()

amsim_unit_test(test_model)
target_link_libraries(test_model PRIVATE amsim_mujoco_oracle)
# The general rigid-body tree model: against the closed form, its properties, no allocation.
amsim_unit_test(test_tree_model)
target_link_libraries(test_tree_model PRIVATE amsim_allocation_counter)
# URDF files (models/ and inline documents) as the tree; one test per rejected input.
amsim_unit_test(test_urdf_model)
target_link_libraries(test_urdf_model PRIVATE amsim_urdf)
target_compile_definitions(test_urdf_model PRIVATE AMSIM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
# The shapes of URDF links (visual, collision, materials) for drawing.
amsim_unit_test(test_urdf_shapes)
target_link_libraries(test_urdf_shapes PRIVATE amsim_urdf)
target_compile_definitions(test_urdf_shapes PRIVATE AMSIM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
# The vehicle description clients draw from: poses from it against the tree model's.
amsim_unit_test(test_vehicle_description)
target_link_libraries(test_vehicle_description PRIVATE amsim_vehicle)
target_compile_definitions(test_vehicle_description PRIVATE AMSIM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models"
  AMSIM_WEB_FIXTURES_DIR="${PROJECT_SOURCE_DIR}/web/test/fixtures")
# The tree model against MuJoCo: the shipped models and random trees.
amsim_unit_test(test_tree_mujoco)
target_link_libraries(test_tree_mujoco PRIVATE amsim_mujoco_oracle amsim_urdf)
target_compile_definitions(test_tree_mujoco PRIVATE AMSIM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
amsim_unit_test(test_controllers)
amsim_unit_test(test_observer)
amsim_unit_test(test_integrator)
amsim_unit_test(test_metrics)
amsim_unit_test(test_simulation)
target_link_libraries(test_simulation PRIVATE amsim_allocation_counter)
amsim_unit_test(test_actuators)
add_subdirectory(server)
add_subdirectory(archive)

# The scenario JSON format and the CLI's model command (real binary) against MuJoCo.
amsim_unit_test(test_scenario_json)
target_link_libraries(test_scenario_json PRIVATE amsim_io)
target_compile_definitions(test_scenario_json PRIVATE AMSIM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
# URDF vehicles in closed loop: the shipped scenarios track, tree = closed form, no allocation.
amsim_unit_test(test_vehicle_runs)
target_link_libraries(test_vehicle_runs PRIVATE amsim_io amsim_allocation_counter)
target_compile_definitions(test_vehicle_runs PRIVATE AMSIM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
amsim_unit_test(test_convergence)
target_link_libraries(test_convergence PRIVATE amsim_io)
amsim_unit_test(test_study_stepper)
target_link_libraries(test_study_stepper PRIVATE amsim_study)
# The real binary's model command against MuJoCo: end to end.
add_executable(test_model_cli test_model_cli.cpp)
target_link_libraries(test_model_cli PRIVATE amsim_mujoco_oracle amsim_io amsim_urdf GTest::gtest_main)
target_compile_definitions(test_model_cli PRIVATE AMSIM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
gtest_discover_tests(test_model_cli DISCOVERY_TIMEOUT 60 PROPERTIES LABELS e2e)
target_compile_definitions(test_model_cli PRIVATE AMSIM_BINARY="$<TARGET_FILE:amsim>")
add_dependencies(test_model_cli amsim)

# The CLI end to end (python3 unittest driving build/amsim).
add_test(NAME cli COMMAND python3 -m unittest -v test_cli WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/cli)
set_tests_properties(cli PROPERTIES ENVIRONMENT "AMSIM_BINARY=$<TARGET_FILE:amsim>" TIMEOUT 300 LABELS "e2e;cli")
# amsim study: grid = run calls, shards merged = unsharded, resume after SIGKILL, bad specs.
add_test(NAME cli_study COMMAND python3 -m unittest -v test_study WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/cli)
set_tests_properties(cli_study PROPERTIES ENVIRONMENT "AMSIM_BINARY=$<TARGET_FILE:amsim>" TIMEOUT 300 LABELS "e2e;cli")
# Every CSV amsim writes (run --out, study, merge, the server's study results and samples,
# runs export) read by pandas.read_csv(path) with no arguments. Debian's interpreter: pandas
# comes from the Debian package (scripts/bootstrap --test installs python3-pandas).
add_test(NAME cli_csv_readers COMMAND /usr/bin/python3 -m unittest -v test_csv_readers
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/cli)
set_tests_properties(cli_csv_readers PROPERTIES ENVIRONMENT "AMSIM_BINARY=$<TARGET_FILE:amsim>" TIMEOUT 300 LABELS "e2e;cli")
# deploy/slurm/study.sbatch on a private single-node Slurm (munged, slurmctld, slurmd).
add_test(NAME slurm_study COMMAND python3 -m unittest -v test_slurm WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/slurm)
set_tests_properties(slurm_study PROPERTIES ENVIRONMENT "AMSIM_BINARY=$<TARGET_FILE:amsim>" TIMEOUT 600 LABELS "e2e;slurm")
add_subdirectory(browser)
add_subdirectory(dds)
add_subdirectory(docker)
