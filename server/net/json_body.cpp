#include "server/net/json_body.hpp"

#include "sim/core/error.hpp"

namespace amsim::net {

namespace {
// Nesting depth of arrays and objects outside strings; stops early past the limit.
int nestingDepth(std::string_view text) {
  int depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (char c : text) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
      if (deepest > kMaxJsonDepth) return deepest;
    } else if (c == ']' || c == '}') --depth;
  }
  return deepest;
}
}  // namespace

nlohmann::json parseJsonBody(std::string_view text) {
  if (text.find_first_not_of(" \t\r\n") == std::string_view::npos)
    throw Error(ErrorKind::kInvalidInput, "invalid_json", "the body is empty; a JSON document is required", "");
  if (nestingDepth(text) > kMaxJsonDepth)
    throw Error(ErrorKind::kInvalidInput, "invalid_json",
                "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels", "");
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for 1e999
    throw Error(ErrorKind::kInvalidInput, "invalid_json", std::string("malformed JSON: ") + e.what(), "");
  }
}

}  // namespace amsim::net
