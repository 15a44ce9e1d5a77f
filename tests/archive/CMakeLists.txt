# The run archive: alone (gtest), and through the real server and CLI (python unittest:
# restart, kill -9, replay, export read by pandas, /metrics parsed as Prometheus text,
# read-only and full data dirs).
amsim_unit_test(test_archive)
target_link_libraries(test_archive PRIVATE amsim_archive)
# Runs of any 6 + n coordinates: the codec at 8, 9 and 20, and an archive of schema 6 read
# after the migration.
amsim_unit_test(test_archive_coordinates)
target_link_libraries(test_archive_coordinates PRIVATE amsim_archive)

# Debian's interpreter: pandas and prometheus_client come from Debian packages, and a
# python3 earlier on PATH (pyenv) would not see them.
add_test(NAME archive_server COMMAND /usr/bin/python3 -m unittest -v test_archive_server
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(archive_server PROPERTIES ENVIRONMENT "AMSIM_BINARY=$<TARGET_FILE:amsim>" TIMEOUT 400 LABELS "e2e;archive")

# The archive's page query for GET /api/sessions over 10,000 synthetic runs.
amsim_unit_test(test_archive_listing)
target_link_libraries(test_archive_listing PRIVATE amsim_archive)

# No sample lost under overload: a real server beyond its capacity for a minute, with a
# throttled archive queue; every run complete and bit-identical to a replay.
add_test(NAME archive_overload COMMAND /usr/bin/python3 -m unittest -v test_archive_overload
         WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(archive_overload PROPERTIES ENVIRONMENT "AMSIM_BINARY=$<TARGET_FILE:amsim>" TIMEOUT 900 LABELS "e2e;archive")

# engine/archive_backfill against a real archive: a gap filled bit for bit, refusals.
amsim_unit_test(test_backfill)
target_link_libraries(test_backfill PRIVATE amsim_archive)

# The readers' connection pool: reuse, the bound, readers side by side with the writer.
amsim_unit_test(test_reader_pool)
target_link_libraries(test_reader_pool PRIVATE amsim_archive)
