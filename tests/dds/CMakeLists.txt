# DDS tests: real participants in separate processes on loopback. A Fast DDS
# publisher (the DdsBridge in dds_test_publisher, or `amsim serve`), `amsim dds-echo`, and a
# second vendor's reader (Cyclone DDS, C API, idlc on the same IDL), driven by Node tests.
enable_language(C)
find_package(CycloneDDS 0.10 REQUIRED)
find_program(AMSIM_IDLC idlc REQUIRED)
find_program(AMSIM_NODE node REQUIRED)

# idlc and fastddsgen write files of the same names: Cyclone's go to their own directory.
set(cyclone_gen ${CMAKE_CURRENT_BINARY_DIR}/cyclone_gen)
set(cyclone_sources)      # version 1 (idl/amsim.idl, idl/amsim_ros2.idl)
set(cyclone_v2_sources)   # version 2 (idl/amsim_v2.idl, idl/amsim_ros2_v2.idl)
foreach(stem amsim amsim_ros2 amsim_v2 amsim_ros2_v2)
  set(idl ${PROJECT_SOURCE_DIR}/idl/${stem}.idl)
  add_custom_command(
    OUTPUT ${cyclone_gen}/${stem}.c ${cyclone_gen}/${stem}.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${cyclone_gen}
    COMMAND ${AMSIM_IDLC} -o ${cyclone_gen} ${idl}
    DEPENDS ${idl}
    COMMENT "idlc ${stem}.idl (Cyclone DDS)"
    VERBATIM)
  if(stem MATCHES "_v2$")
    list(APPEND cyclone_v2_sources ${cyclone_gen}/${stem}.c)
  else()
    list(APPEND cyclone_sources ${cyclone_gen}/${stem}.c)
  endif()
endforeach()
add_executable(amsim_cyclone_reader cyclone_reader.c ${cyclone_sources})
target_include_directories(amsim_cyclone_reader PRIVATE ${cyclone_gen})
target_link_libraries(amsim_cyclone_reader PRIVATE CycloneDDS::ddsc)
set_target_properties(amsim_cyclone_reader PROPERTIES C_STANDARD 11)

# The version 2 reader: built from the v2 IDL alone, as a v2-only client would be.
add_executable(amsim_cyclone_reader_v2 cyclone_reader_v2.c ${cyclone_v2_sources})
target_include_directories(amsim_cyclone_reader_v2 PRIVATE ${cyclone_gen})
target_link_libraries(amsim_cyclone_reader_v2 PRIVATE CycloneDDS::ddsc)
set_target_properties(amsim_cyclone_reader_v2 PROPERTIES C_STANDARD 11)

# The Cyclone DDS external controller (answers amsim/control_request, or with --v2
# amsim/v2/control_request: both versions' types in one program).
add_executable(amsim_cyclone_controller cyclone_controller.c ${cyclone_sources} ${cyclone_v2_sources})
target_include_directories(amsim_cyclone_controller PRIVATE ${cyclone_gen})
target_link_libraries(amsim_cyclone_controller PRIVATE CycloneDDS::ddsc m)
set_target_properties(amsim_cyclone_controller PROPERTIES C_STANDARD 11)

add_executable(amsim_dds_test_publisher dds_test_publisher.cpp)
target_link_libraries(amsim_dds_test_publisher PRIVATE amsim_dds)

# The v2 converters in process: 8- and 20-coordinate samples, sizes, values, no allocation.
# Its tests are named dds.<Suite>.<Test>, so that `ctest -R dds` runs them with the rest.
add_executable(test_dds_convert_v2 test_dds_convert_v2.cpp)
target_link_libraries(test_dds_convert_v2 PRIVATE amsim_dds amsim_test_support amsim_allocation_counter GTest::gtest_main)
gtest_discover_tests(test_dds_convert_v2 TEST_PREFIX "dds." DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

set(dds_env
  "AMSIM_BIN=$<TARGET_FILE:amsim>"
  "AMSIM_DDS_PUBLISHER=$<TARGET_FILE:amsim_dds_test_publisher>"
  "AMSIM_CYCLONE_READER=$<TARGET_FILE:amsim_cyclone_reader>"
  "AMSIM_CYCLONE_READER_V2=$<TARGET_FILE:amsim_cyclone_reader_v2>"
  "AMSIM_CYCLONE_CONTROLLER=$<TARGET_FILE:amsim_cyclone_controller>"
  "AMSIM_DDS_PROFILE=${PROJECT_SOURCE_DIR}/server/dds/profiles/loopback.xml")
# Each test file uses its own DDS domains, so they may run in parallel.
foreach(name bridge_interop server_e2e server_shutdown external_control topics_v2)
  add_test(NAME dds_${name}
           COMMAND ${AMSIM_NODE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/${name}.test.mjs)
  set_tests_properties(dds_${name} PROPERTIES ENVIRONMENT "${dds_env}" TIMEOUT 120 LABELS "e2e;dds")
endforeach()
