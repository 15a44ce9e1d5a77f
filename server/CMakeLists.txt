# JSON/CSV formats shared by the CLI and the server (nlohmann-json; no networking).
# The scenario JSON Schema lives in docs/ and is compiled in, so /api/schema and the
# documentation cannot disagree.
set(AMSIM_SCHEMA_FILE ${PROJECT_SOURCE_DIR}/docs/scenario.schema.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${AMSIM_SCHEMA_FILE})
file(READ ${AMSIM_SCHEMA_FILE} AMSIM_SCENARIO_SCHEMA)
configure_file(io/schema.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/schema.cpp @ONLY)
add_library(amsim_io STATIC
  io/json_read.cpp
  io/scenario_json.cpp
  io/presets.cpp
  io/result_json.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/generated/schema.cpp)
target_include_directories(amsim_io PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amsim_io PUBLIC amsim_sim nlohmann_json::nlohmann_json)

# Command-line front end: run, compare, model, presets, schema.
add_library(amsim_cli STATIC
  cli/run_commands.cpp
  cli/progress.cpp)
target_include_directories(amsim_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amsim_cli PUBLIC amsim_io CLI11::CLI11)

add_executable(amsim main.cpp)
target_link_libraries(amsim PRIVATE amsim_cli)
