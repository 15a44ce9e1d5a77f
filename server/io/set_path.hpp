// The `--set` path language of `amsim run`, `amsim controller` and study grids: a dotted
// path with list indices either way ("controller.gains.k", "initial.xi[2]",
// "disturbance[0].amplitude", "model.links.1.length") set to a value in a scenario document.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace amsim::io {

// Splits a path into segments (an index is a segment of digits); throws an Error naming a
// malformed path.
std::vector<std::string> splitSetPath(const std::string& path);

// Sets that path in a scenario document to `value`. A list the document holds must have
// the index (else an "out_of_range" Error naming the path); elsewhere the path becomes a
// patch object the scenario reader merges onto the preset, checking names and indices.
void setPathValue(nlohmann::json& document, const std::string& path, const nlohmann::json& value);

// setPathValue with the value given as text: JSON if it parses as JSON, else a string.
void setPath(nlohmann::json& document, const std::string& path, const std::string& value_text);

}  // namespace amsim::io
