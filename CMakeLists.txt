cmake_minimum_required(VERSION 3.25)
project(amsim VERSION 0.1.0 LANGUAGES CXX)

# Release unless told otherwise: the simulation core is benchmarked and the paper
# scenario needs 100,000 steps.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(AMSIM_BUILD_TESTS "Build the test suite" ON)
option(AMSIM_BUILD_BENCH "Build the benchmarks" ON)
option(AMSIM_NATIVE "Optimize for this machine's CPU (-march=native)" OFF)
# An instruction-set level for the whole build, e.g. x86-64-v3 (AVX2, FMA): scripts/serve and
# scripts/test pass it when this machine runs it; the container image stays portable (empty).
set(AMSIM_MARCH "" CACHE STRING "-march= for the whole build (empty: the compiler's portable default)")

add_compile_options(-Wall -Wextra -Wpedantic)
# Nothing reads errno from libm; without this, every sqrt keeps a library-call fallback.
add_compile_options(-fno-math-errno)
if(AMSIM_NATIVE)
  add_compile_options(-march=native)
elseif(AMSIM_MARCH)
  add_compile_options(-march=${AMSIM_MARCH})
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost 1.81 REQUIRED CONFIG)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)

add_subdirectory(sim/core)
add_subdirectory(control)
add_subdirectory(sim)
add_subdirectory(server)

# The binary is build/amsim.
set_target_properties(amsim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

if(AMSIM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(AMSIM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
