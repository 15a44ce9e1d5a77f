# DDS publishing benchmark: bench/dds/run_dds_bench.sh runs the two processes.
if(TARGET amsim_dds)
  add_executable(bench_dds_publisher bench_dds_publisher.cpp)
  target_link_libraries(bench_dds_publisher PRIVATE amsim_dds)
  add_executable(bench_dds_subscriber bench_dds_subscriber.cpp)
  target_link_libraries(bench_dds_subscriber PRIVATE amsim_dds)
endif()
