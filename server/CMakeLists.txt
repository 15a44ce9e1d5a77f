# JSON/CSV formats shared by the CLI and the server (nlohmann-json; no networking).
add_library(amsim_io STATIC
  io/scenario_json.cpp
  io/presets.cpp
  io/schema.cpp
  io/result_json.cpp)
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
