// `amsim serve`: the long-running server (sessions, HTTP JSON API, WebSocket, dashboard
// files, DDS publishing) until SIGINT or SIGTERM.
#pragma once

#include <CLI/CLI.hpp>

namespace amsim::server {

void addServeCommand(CLI::App& app);

}  // namespace amsim::server
