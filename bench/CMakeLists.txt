# Benchmarks of the simulation core (Google Benchmark): build/bench/bench_core.
find_package(benchmark REQUIRED)

add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE amsim_sim amsim_urdf benchmark::benchmark)
# The general tree model runs on the shipped model files.
target_compile_definitions(bench_core PRIVATE AMSIM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")

# MuJoCo on the same vehicle, for comparison, when the model oracle (which writes the
# MuJoCo model and links MuJoCo) is part of the build.
if(TARGET amsim_mujoco_oracle)
  target_link_libraries(bench_core PRIVATE amsim_mujoco_oracle)
  target_include_directories(bench_core PRIVATE ${MUJOCO_INCLUDE_DIR})
  target_compile_definitions(bench_core PRIVATE AMSIM_BENCH_MUJOCO)
endif()
# The run archive's write throughput: build/bench/bench_archive.
add_executable(bench_archive bench_archive.cpp)
target_link_libraries(bench_archive PRIVATE amsim_archive benchmark::benchmark)

add_subdirectory(dds)

# An archive of N synthetic runs for the sessions list benchmark (bench/sessions).
add_executable(bench_fill_archive sessions/fill_archive.cpp)
target_link_libraries(bench_fill_archive PRIVATE amsim_archive)

# The machine's real-time floor, run beside the real-time benchmarks (bench/load/load.mjs).
find_package(Threads REQUIRED)
add_executable(bench_floor_probe floor/floor_probe.cpp)
target_link_libraries(bench_floor_probe PRIVATE Threads::Threads)
