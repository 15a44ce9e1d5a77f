// The batch subcommands: run, compare, model, presets, schema.
#pragma once

#include <CLI/CLI.hpp>

namespace amsim::cli {

void addRunCommands(CLI::App& app);

}  // namespace amsim::cli
