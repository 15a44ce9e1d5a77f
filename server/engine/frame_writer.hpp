// Writes a telemetry frame straight to text: the same JSON object as io::sampleToJson plus
// "session" and "wall", without building a JSON tree (a frame is serialized for every
// streamed sample of every session, on the simulation worker, so this is a hot path).
// Numbers use the shortest text that reads back to the same double; non-finite become null,
// as nlohmann::json prints them.
#pragma once

#include "sim/sample.hpp"

#include <string>
#include <string_view>

namespace amsim::engine {

void writeSampleFrame(std::string& out, const sim::Sample& sample, std::string_view session_id,
                      double wall_unix_seconds);

}  // namespace amsim::engine
