// Parses a client's JSON text with a nesting limit (deep documents would exhaust the
// stack when destroyed or printed). Throws amsim::Error (kInvalidInput,
// code "invalid_json").
#pragma once

#include <nlohmann/json.hpp>

#include <string_view>

namespace amsim::net {

inline constexpr int kMaxJsonDepth = 64;

nlohmann::json parseJsonBody(std::string_view text);

}  // namespace amsim::net
