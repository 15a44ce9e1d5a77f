// `amsim dds-echo`: subscribes to one amsim topic and prints each sample as a JSON line
// (a user's first DDS client, and the Fast DDS reader of the tests).
#pragma once

#include <CLI/CLI.hpp>

namespace amsim::dds {

void addEchoCommand(CLI::App& app);

}  // namespace amsim::dds
