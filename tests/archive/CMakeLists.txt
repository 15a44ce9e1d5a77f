# The run archive: alone (gtest), and through the real server and CLI (python unittest:
# restart, kill -9, replay, export read by pandas, /metrics parsed as Prometheus text,
# read-only and full data dirs).
add_executable(test_archive test_archive.cpp)
target_link_libraries(test_archive PRIVATE amsim_archive GTest::gtest_main)
gtest_discover_tests(test_archive DISCOVERY_TIMEOUT 60)

# Debian's interpreter: pandas and prometheus_client come from Debian packages, and a
# python3 earlier on PATH (pyenv) would not see them.
add_test(NAME archive_server COMMAND /usr/bin/python3 -m unittest -v test_archive_server
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(archive_server PROPERTIES ENVIRONMENT "AMSIM_BINARY=$<TARGET_FILE:amsim>" TIMEOUT 400)

# The archive's page query for GET /api/sessions over 10,000 synthetic runs.
add_executable(test_archive_listing test_archive_listing.cpp)
target_link_libraries(test_archive_listing PRIVATE amsim_archive GTest::gtest_main)
gtest_discover_tests(test_archive_listing DISCOVERY_TIMEOUT 60)

# No sample lost under overload: a real server beyond its capacity for a minute, with a
# throttled archive queue; every run complete and bit-identical to a replay.
add_test(NAME archive_overload COMMAND /usr/bin/python3 -m unittest -v test_archive_overload
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(archive_overload PROPERTIES ENVIRONMENT "AMSIM_BINARY=$<TARGET_FILE:amsim>" TIMEOUT 900)

# engine/archive_backfill against a real archive: a gap filled bit for bit, refusals.
add_executable(test_backfill test_backfill.cpp)
target_link_libraries(test_backfill PRIVATE amsim_archive GTest::gtest_main)
gtest_discover_tests(test_backfill DISCOVERY_TIMEOUT 60)

# The readers' connection pool: reuse, the bound, readers side by side with the writer.
add_executable(test_reader_pool test_reader_pool.cpp)
target_link_libraries(test_reader_pool PRIVATE amsim_archive GTest::gtest_main)
gtest_discover_tests(test_reader_pool DISCOVERY_TIMEOUT 60)
