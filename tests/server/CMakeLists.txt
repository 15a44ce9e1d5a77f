# Integration tests of `amsim serve`: each file starts the real server on an ephemeral
# 127.0.0.1 port and talks to it with Node's fetch and the `ws` package (installed from
# package-lock.json by scripts/bootstrap).
find_program(AMSIM_NODE node REQUIRED)
set(server_tests lifecycle telemetry fanout control_socket errors access determinism shutdown foxglove mcap_export vehicle_archive external_control
    control_encoding studies sessions_list scheduling)
foreach(name IN LISTS server_tests)
  add_test(NAME server_${name}
           COMMAND ${AMSIM_NODE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/${name}.test.mjs)
  set_tests_properties(server_${name} PROPERTIES
    ENVIRONMENT "AMSIM_BIN=$<TARGET_FILE:amsim>"
    TIMEOUT 120
    LABELS "e2e;server")
endforeach()

# The libFuzzer target over the request/scenario/command parsers (tests/fuzz), built with
# clang in its own build tree and run for 20 s; longer runs: tests/fuzz/run_fuzz.sh DIR 600.
find_program(AMSIM_CLANGXX NAMES clang++-16 clang++)
if(AMSIM_CLANGXX)
  add_test(NAME fuzz_api_parsers
           COMMAND ${PROJECT_SOURCE_DIR}/tests/fuzz/run_fuzz.sh ${CMAKE_BINARY_DIR}/fuzz 20)
  set_tests_properties(fuzz_api_parsers PROPERTIES TIMEOUT 900 LABELS "e2e;fuzz")
else()
  message(WARNING "clang++ not found: the fuzz test (tests/fuzz) is not registered; scripts/bootstrap --test installs clang")
endif()

# Unit test of the lateness histogram's quantiles against exact ones.
amsim_unit_test(test_lateness_histogram)
target_link_libraries(test_lateness_histogram PRIVATE amsim_engine)

# Unit test of the telemetry frame writer against io::sampleToJson.
amsim_unit_test(test_frame_writer)
target_link_libraries(test_frame_writer PRIVATE amsim_engine)

# Unit test of the Foxglove payload builders against the model's kinematics.
amsim_unit_test(test_foxglove_messages)
target_link_libraries(test_foxglove_messages PRIVATE amsim_io)
target_compile_definitions(test_foxglove_messages PRIVATE AMSIM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")

# Unit test of the control requests' and commands' encodings (JSON and binary, field
# selection, the command scan against the full parse) and of the command path's allocations.
amsim_unit_test(test_control_wire)
target_link_libraries(test_control_wire PRIVATE amsim_api amsim_allocation_counter)
target_compile_definitions(test_control_wire PRIVATE AMSIM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")

# The held wakes of a worker's tick (server/sys/wake_batch.hpp).
amsim_unit_test(test_wake_batch)
target_link_libraries(test_wake_batch PRIVATE amsim_engine)

# The pure API layer and the outbound queue, with no sockets.
amsim_unit_test(test_router)
target_link_libraries(test_router PRIVATE amsim_api)
target_compile_definitions(test_router PRIVATE AMSIM_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
amsim_unit_test(test_client_channel)
target_link_libraries(test_client_channel PRIVATE amsim_engine)

# The session manager and the simulation workers, in process (no front end, DDS or archive).
amsim_unit_test(test_session_manager)
target_link_libraries(test_session_manager PRIVATE amsim_engine)
amsim_unit_test(test_simulation_pool)
target_link_libraries(test_simulation_pool PRIVATE amsim_engine)
