// `amsim controller`: a built-in control law run out of process through the public
// external-control protocol, for a session with controller.type = "external".
#pragma once

#include <CLI/CLI.hpp>

namespace amsim::cli {

void addControllerCommand(CLI::App& app);

}  // namespace amsim::cli
