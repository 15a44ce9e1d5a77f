# Integration tests of `amsim serve`: each file starts the real server on an ephemeral
# 127.0.0.1 port and talks to it with Node's fetch and the `ws` package (installed from
# package-lock.json by scripts/bootstrap).
find_program(AMSIM_NODE node REQUIRED)
set(server_tests lifecycle telemetry control_socket errors access determinism shutdown)
foreach(name IN LISTS server_tests)
  add_test(NAME server_${name}
           COMMAND ${AMSIM_NODE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/${name}.test.mjs)
  set_tests_properties(server_${name} PROPERTIES
    ENVIRONMENT "AMSIM_BIN=$<TARGET_FILE:amsim>"
    TIMEOUT 120
    LABELS server)
endforeach()

# Unit test of the telemetry frame writer against io::sampleToJson.
add_executable(test_frame_writer test_frame_writer.cpp)
target_link_libraries(test_frame_writer PRIVATE amsim_engine GTest::gtest_main)
gtest_discover_tests(test_frame_writer DISCOVERY_TIMEOUT 60)
