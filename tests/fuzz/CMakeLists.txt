# libFuzzer target over the server's request, scenario and command parsers. A separate
# project so it can be built with clang (-fsanitize=fuzzer,address,undefined) whatever
# compiler the main build uses:
#   cmake -S tests/fuzz -B build/fuzz -DCMAKE_CXX_COMPILER=clang++ && cmake --build build/fuzz
#   build/fuzz/fuzz_api -max_total_time=600 tests/fuzz/corpus   # longer runs on demand
cmake_minimum_required(VERSION 3.25)
project(amsim_fuzz LANGUAGES CXX)
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "the fuzz target needs clang (libFuzzer); configure with -DCMAKE_CXX_COMPILER=clang++")
endif()
set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
set(sanitizers "-fsanitize=address,undefined -fno-sanitize-recover=undefined")
set(CMAKE_CXX_FLAGS "${CMAKE_CXX_FLAGS} -fsanitize=fuzzer-no-link ${sanitizers}")
set(AMSIM_BUILD_TESTS OFF CACHE BOOL "" FORCE)
set(AMSIM_BUILD_BENCH OFF CACHE BOOL "" FORCE)
# The whole project is configured; only what fuzz_api links is built.
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../.. amsim EXCLUDE_FROM_ALL)
add_executable(fuzz_api fuzz_api.cpp)
target_link_libraries(fuzz_api PRIVATE amsim_api amsim_archive)
separate_arguments(fuzz_link_flags UNIX_COMMAND "-fsanitize=fuzzer ${sanitizers}")
target_link_options(fuzz_api PRIVATE ${fuzz_link_flags})
