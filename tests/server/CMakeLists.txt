# Integration tests of `amsim serve`: each file starts the real server on an ephemeral
# 127.0.0.1 port and talks to it with Node's fetch and the `ws` package (installed from
# package-lock.json by scripts/bootstrap).
find_program(AMSIM_NODE node REQUIRED)
set(server_tests lifecycle telemetry fanout control_socket errors access determinism shutdown foxglove mcap_export external_control
    control_encoding studies sessions_list scheduling)
foreach(name IN LISTS server_tests)
  add_test(NAME server_${name}
           COMMAND ${AMSIM_NODE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/${name}.test.mjs)
  set_tests_properties(server_${name} PROPERTIES
    ENVIRONMENT "AMSIM_BIN=$<TARGET_FILE:amsim>"
    TIMEOUT 120
    LABELS server)
endforeach()

# The libFuzzer target over the request/scenario/command parsers (tests/fuzz), built with
# clang in its own build tree and run for 20 s; longer runs: tests/fuzz/run_fuzz.sh DIR 600.
find_program(AMSIM_CLANGXX NAMES clang++-16 clang++)
if(AMSIM_CLANGXX)
  add_test(NAME fuzz_api_parsers
           COMMAND ${PROJECT_SOURCE_DIR}/tests/fuzz/run_fuzz.sh ${CMAKE_BINARY_DIR}/fuzz 20)
  set_tests_properties(fuzz_api_parsers PROPERTIES TIMEOUT 900 LABELS fuzz)
else()
  message(WARNING "clang++ not found: the fuzz test (tests/fuzz) is not registered; scripts/bootstrap --test installs clang")
endif()

# Unit test of the lateness histogram's quantiles against exact ones.
add_executable(test_lateness_histogram test_lateness_histogram.cpp)
target_link_libraries(test_lateness_histogram PRIVATE amsim_engine GTest::gtest_main)
gtest_discover_tests(test_lateness_histogram DISCOVERY_TIMEOUT 60)

# Unit test of the telemetry frame writer against io::sampleToJson.
add_executable(test_frame_writer test_frame_writer.cpp)
target_link_libraries(test_frame_writer PRIVATE amsim_engine GTest::gtest_main)
gtest_discover_tests(test_frame_writer DISCOVERY_TIMEOUT 60)

# Unit test of the Foxglove payload builders against the model's kinematics.
add_executable(test_foxglove_messages test_foxglove_messages.cpp)
target_link_libraries(test_foxglove_messages PRIVATE amsim_io GTest::gtest_main)
gtest_discover_tests(test_foxglove_messages DISCOVERY_TIMEOUT 60)

# Unit test of the control requests' and commands' encodings (JSON and binary, field
# selection, the command scan against the full parse) and of the command path's allocations.
add_executable(test_control_wire test_control_wire.cpp)
target_link_libraries(test_control_wire PRIVATE amsim_api amsim_allocation_counter GTest::gtest_main)
gtest_discover_tests(test_control_wire DISCOVERY_TIMEOUT 60)

# The held wakes of a worker's tick (server/sys/wake_batch.hpp).
add_executable(test_wake_batch test_wake_batch.cpp)
target_link_libraries(test_wake_batch PRIVATE amsim_engine GTest::gtest_main)
gtest_discover_tests(test_wake_batch DISCOVERY_TIMEOUT 60)
