// amsim study SPEC [--out DIR] [--jobs N] [--shard I/N] and amsim study merge: parameter
// sweeps and Monte Carlo studies on every core, resumable, splittable into shards.
#pragma once

#include <CLI/CLI.hpp>

namespace amsim::cli {

void addStudyCommand(CLI::App& app);

}  // namespace amsim::cli
