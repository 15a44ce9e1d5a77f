// `amsim runs list|show|export|delete`: the run archive of `amsim serve --data-dir` from
// the command line. Reading works while a server runs (WAL readers never block it).
#pragma once

#include <CLI/CLI.hpp>

namespace amsim::cli {

void addRunsCommand(CLI::App& app);

}  // namespace amsim::cli
