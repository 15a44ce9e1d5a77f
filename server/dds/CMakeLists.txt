# DDS publishing (Fast DDS 2.9): types generated from idl/ at build time, the bridge that
# publishes sessions, and the `amsim dds-echo` client.
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(Threads REQUIRED)
include(${PROJECT_SOURCE_DIR}/idl/fastdds_generate.cmake)

# Generated headers are included as "amsim_idl/<name>.h".
set(AMSIM_FASTDDS_GEN_ROOT ${CMAKE_BINARY_DIR}/generated/fastdds)
set(gen_dir ${AMSIM_FASTDDS_GEN_ROOT}/amsim_idl)
amsim_fastdds_generate(amsim_idl_sources ${PROJECT_SOURCE_DIR}/idl/amsim.idl ${gen_dir})
amsim_fastdds_generate(amsim_ros2_idl_sources ${PROJECT_SOURCE_DIR}/idl/amsim_ros2.idl ${gen_dir})
# Version 2 (n coordinates, bounded sequences): its own files, so amsim.idl stays as it was.
amsim_fastdds_generate(amsim_v2_idl_sources ${PROJECT_SOURCE_DIR}/idl/amsim_v2.idl ${gen_dir})
amsim_fastdds_generate(amsim_ros2_v2_idl_sources ${PROJECT_SOURCE_DIR}/idl/amsim_ros2_v2.idl ${gen_dir})

add_library(amsim_dds_types STATIC ${amsim_idl_sources} ${amsim_ros2_idl_sources}
                                   ${amsim_v2_idl_sources} ${amsim_ros2_v2_idl_sources})
target_include_directories(amsim_dds_types PUBLIC ${AMSIM_FASTDDS_GEN_ROOT})
target_link_libraries(amsim_dds_types PUBLIC fastrtps fastcdr)

add_library(amsim_dds STATIC
  participant.cpp
  dds_bridge.cpp
  endpoints.cpp
  qos.cpp
  vehicle.cpp
  echo_command.cpp
  control_client.cpp)
target_include_directories(amsim_dds PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amsim_dds
  PUBLIC amsim_sim amsim_dds_types CLI11::CLI11 nlohmann_json::nlohmann_json
  PRIVATE amsim_log Threads::Threads)

# The shipped profiles (loopback) are found by tests next to the sources.
set(AMSIM_DDS_LOOPBACK_PROFILE ${CMAKE_CURRENT_SOURCE_DIR}/profiles/loopback.xml
    CACHE INTERNAL "Fast DDS profile for loopback-only DDS (tests)")
