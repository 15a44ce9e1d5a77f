# JSON/CSV formats shared by the CLI and the server (nlohmann-json; no networking).
# The scenario JSON Schema lives in docs/ and is compiled in, so /api/schema and the
# documentation cannot disagree.
set(AMSIM_SCHEMA_FILE ${PROJECT_SOURCE_DIR}/docs/scenario.schema.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${AMSIM_SCHEMA_FILE})
file(READ ${AMSIM_SCHEMA_FILE} AMSIM_SCENARIO_SCHEMA)
configure_file(io/schema.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/schema.cpp @ONLY)
# The model scenarios of models/ with their URDFs, compiled in as presets.
foreach(model_file arm3_pyp.json arm3_pyp.urdf dual_arm.json dual_arm.urdf)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/models/${model_file})
endforeach()
file(READ ${PROJECT_SOURCE_DIR}/models/arm3_pyp.json AMSIM_MODEL_ARM3_JSON)
file(READ ${PROJECT_SOURCE_DIR}/models/arm3_pyp.urdf AMSIM_MODEL_ARM3_URDF)
file(READ ${PROJECT_SOURCE_DIR}/models/dual_arm.json AMSIM_MODEL_DUAL_JSON)
file(READ ${PROJECT_SOURCE_DIR}/models/dual_arm.urdf AMSIM_MODEL_DUAL_URDF)
configure_file(io/model_files.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/model_files.cpp @ONLY)
# The version string, from PROJECT_VERSION.
configure_file(version/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/amsim/version.hpp @ONLY)
add_library(amsim_version INTERFACE)
target_include_directories(amsim_version INTERFACE ${CMAKE_CURRENT_BINARY_DIR}/generated)

add_library(amsim_io STATIC
  io/json_read.cpp
  io/scenario_json.cpp
  io/controller_catalog.cpp
  io/set_path.cpp
  io/presets.cpp
  io/result_json.cpp
  io/sample_set.cpp
  io/foxglove_messages.cpp
  io/foxglove_vehicle.cpp
  io/mcap_export.cpp
  io/mcap_writer.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/generated/schema.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/generated/model_files.cpp)
target_include_directories(amsim_io PUBLIC ${PROJECT_SOURCE_DIR})
# MCAP chunks are zstd-compressed and CRC-32 checked (zlib).
find_package(zstd REQUIRED)
find_package(ZLIB REQUIRED)
target_link_libraries(amsim_io PUBLIC amsim_sim amsim_version nlohmann_json::nlohmann_json)
# amsim_vehicle: the Foxglove scene draws a URDF vehicle's shapes from its description.
target_link_libraries(amsim_io PRIVATE zstd::libzstd_shared ZLIB::ZLIB amsim_urdf amsim_vehicle)

# URDF files as sim's rigid-body tree (Debian's liburdfdom; TinyXML-2 for the file's joint
# order and structure checks). Its own target: the scenario reader (model.urdf,
# model.urdf_text) links it privately; sim/ stays free of it.
find_package(urdfdom REQUIRED)
find_package(tinyxml2 REQUIRED)
add_library(amsim_urdf STATIC io/urdf_model.cpp)
target_include_directories(amsim_urdf PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amsim_urdf PUBLIC amsim_sim PRIVATE urdfdom::urdfdom_model tinyxml2::tinyxml2)
# A vehicle's description for clients (coordinates, bodies, shapes) as JSON: from a URDF or
# the closed-form model's parameters.
add_library(amsim_vehicle STATIC io/vehicle_description.cpp)
target_include_directories(amsim_vehicle PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amsim_vehicle PUBLIC amsim_urdf amsim_sim nlohmann_json::nlohmann_json)

# Studies: spec expansion and the results table (no threads, no files).
add_library(amsim_study STATIC
  study/study_spec.cpp
  study/study_table.cpp
  study/study_run_stepper.cpp)
target_include_directories(amsim_study PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amsim_study PUBLIC amsim_io)

# Command-line front end: run, compare, model, presets, schema, study.
add_library(amsim_cli STATIC
  cli/run_commands.cpp
  cli/study_command.cpp
  cli/progress.cpp)
target_include_directories(amsim_cli PUBLIC ${PROJECT_SOURCE_DIR})
find_package(Threads REQUIRED)
target_link_libraries(amsim_cli PUBLIC amsim_io amsim_study CLI11::CLI11 Threads::Threads)

add_executable(amsim main.cpp)
target_link_libraries(amsim PRIVATE amsim_cli)

# Structured logs (spdlog, asynchronous: a slow stderr never blocks a caller).
find_package(spdlog REQUIRED)
add_library(amsim_log STATIC log/log.cpp)
target_include_directories(amsim_log PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amsim_log PUBLIC nlohmann_json::nlohmann_json PRIVATE spdlog::spdlog)

# DDS publishing and `amsim dds-echo`.
add_subdirectory(dds)
target_link_libraries(amsim PRIVATE amsim_dds)

# The server: the session engine, the pure API layer (router, /api/ws protocol,
# static files; WebSocket protocols without sockets), the Beast front (net/http_server,
# http_session, ws_session, wake_queue, shared_state, beast_names: the only files that include Beast,
# with the `amsim controller` client) and `amsim serve`.
find_package(Threads REQUIRED)
add_library(amsim_engine STATIC
  engine/applied_control.cpp
  engine/archive_backfill.cpp
  engine/archive_feed.cpp
  engine/binary_control_frame.cpp
  engine/client_channel.cpp
  engine/command_log.cpp
  engine/control_link.cpp
  engine/control_request_format.cpp
  engine/control_request_writer.cpp
  engine/frame_writer.cpp
  engine/lateness_histogram.cpp
  engine/run_options.cpp
  engine/sample_history.cpp
  engine/session.cpp
  engine/session_list.cpp
  engine/session_views.cpp
  engine/session_external_control.cpp
  engine/study_service.cpp
  engine/session_manager.cpp
  engine/simulation_pool.cpp
  sys/realtime_scheduling.cpp)
target_include_directories(amsim_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(amsim_engine PUBLIC amsim_io amsim_vehicle amsim_study amsim_log Threads::Threads)

# The run archive: SQLite through SQLiteCpp, behind engine::RunArchive, and
# `amsim runs` reading it.
find_package(SQLiteCpp REQUIRED)
add_library(amsim_archive STATIC
  archive/archive_writer.cpp
  archive/control_codec.cpp
  archive/data_dir_lock.cpp
  archive/database.cpp
  archive/listing_sql.cpp
  archive/reader_pool.cpp
  archive/recovery.cpp
  archive/retention.cpp
  archive/run_store.cpp
  archive/run_views.cpp
  archive/sample_codec.cpp
  archive/schema.cpp
  archive/sqlite_archive.cpp
  archive/study_store.cpp)
target_link_libraries(amsim_archive PUBLIC amsim_engine SQLiteCpp)
add_library(amsim_runs_cli STATIC cli/runs_command.cpp)
target_link_libraries(amsim_runs_cli PUBLIC amsim_archive CLI11::CLI11)
target_link_libraries(amsim PRIVATE amsim_runs_cli)
add_library(amsim_api STATIC
  net/access_control.cpp
  net/api_error.cpp
  net/control_command_scan.cpp
  net/control_protocol.cpp
  net/foxglove_channels.cpp
  net/foxglove_protocol.cpp
  net/controller_protocol.cpp
  net/json_body.cpp
  net/metrics_text.cpp
  net/request_target.cpp
  net/router.cpp
  net/session_list_params.cpp
  net/static_files.cpp
  net/stream_protocol.cpp
  net/ws_protocol_factory.cpp
  net/ws_upgrade.cpp)
target_link_libraries(amsim_api PUBLIC amsim_engine)
add_library(amsim_net STATIC
  net/http_server.cpp
  net/http_session.cpp
  net/wake_queue.cpp
  net/ws_session.cpp
  net/controller_client.cpp)
target_link_libraries(amsim_net PUBLIC amsim_api Boost::headers)
add_library(amsim_serve STATIC serve_command.cpp)
target_link_libraries(amsim_serve PUBLIC amsim_net amsim_archive CLI11::CLI11)
if(TARGET amsim_dds)
  target_link_libraries(amsim_serve PRIVATE amsim_dds)
  target_compile_definitions(amsim_serve PRIVATE AMSIM_HAVE_DDS)
endif()
target_link_libraries(amsim PRIVATE amsim_serve)
# `amsim controller`: a built-in law as an external controller (the client end of the
# controller socket).
add_library(amsim_controller_cli STATIC cli/controller_command.cpp)
target_link_libraries(amsim_controller_cli PUBLIC amsim_net CLI11::CLI11)
if(TARGET amsim_dds)
  target_link_libraries(amsim_controller_cli PRIVATE amsim_dds)
  target_compile_definitions(amsim_controller_cli PRIVATE AMSIM_HAVE_DDS)
endif()
target_link_libraries(amsim PRIVATE amsim_controller_cli)
