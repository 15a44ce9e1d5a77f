// JSON text of a value that may hold client-supplied strings: invalid UTF-8 is replaced
// instead of throwing (nlohmann's default), so echoing bad input can never fail.
#pragma once

#include <nlohmann/json.hpp>

#include <string>

namespace amsim::io {

inline std::string toText(const nlohmann::json& value) {
  return value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace amsim::io
