#include "server/io/set_path.hpp"

#include "server/io/json_read.hpp"

#include <algorithm>
#include <cctype>

namespace amsim::io {

std::vector<std::string> splitSetPath(const std::string& path) {
  if (path.empty()) failField("", "--set needs path=value with a non-empty path", "invalid_value");
  std::vector<std::string> segments;
  std::string current;
  bool after_index = false;  // "a[2].b": the dot after "]" only separates
  for (std::size_t i = 0; i < path.size(); ++i) {
    const char ch = path[i];
    if (ch == '.') {
      if (current.empty() && !after_index) failField(path, "empty path segment in '" + path + "'", "invalid_value");
      if (!current.empty()) segments.push_back(std::move(current));
      current.clear();
      after_index = false;
    } else if (ch == '[') {
      if (current.empty() && !after_index) failField(path, "a list index needs a name before it in '" + path + "'", "invalid_value");
      if (!current.empty()) segments.push_back(std::move(current));
      current.clear();
      const std::size_t close = path.find(']', i);
      const std::string index = path.substr(i + 1, close == std::string::npos ? std::string::npos : close - i - 1);
      if (close == std::string::npos || index.empty() || index.size() > 6 ||
          !std::all_of(index.begin(), index.end(), ::isdigit))
        failField(path, "expected a list index like [2] in '" + path + "'", "invalid_value");
      segments.push_back(index);
      i = close;
      after_index = true;
    } else {
      if (after_index) failField(path, "expected '.' or '[' after ']' in '" + path + "'", "invalid_value");
      current += ch;
    }
  }
  if (!current.empty()) segments.push_back(std::move(current));
  else if (!after_index) failField(path, "empty path segment in '" + path + "'", "invalid_value");
  return segments;
}

void setPathValue(Json& document, const std::string& path, const Json& value) {
  const std::vector<std::string> segments = splitSetPath(path);
  Json* node = &document;
  std::string walked;
  for (std::size_t k = 0; k < segments.size(); ++k) {
    const std::string& key = segments[k];
    const bool last = k + 1 == segments.size();
    const bool is_index = std::all_of(key.begin(), key.end(), ::isdigit);
    walked = joinPath(walked, key);
    if (node->is_array()) {
      // Into a list the document spells out: the index must exist (a patch object keyed
      // by index, below, is how a path reaches into a preset's lists).
      if (!is_index) failField(walked, "'" + key + "' is not a list index; expected [0] to [" +
                                           std::to_string(node->size() - 1) + "]", "invalid_value");
      if (std::stoul(key) >= node->size())
        failField(walked, "list index " + key + " is out of range: the list has " + std::to_string(node->size()) +
                              " element" + (node->size() == 1 ? "" : "s"), "out_of_range");
      node = &(*node)[std::stoul(key)];
    } else {
      // Anything else becomes a patch object keyed by name or index, which the scenario
      // parser merges onto the preset (and range-checks against it).
      if (!node->is_object()) *node = Json::object();
      node = &(*node)[key];
    }
    if (last) *node = value;
  }
}

void setPath(Json& document, const std::string& path, const std::string& value_text) {
  Json value = Json::parse(value_text, nullptr, /*allow_exceptions=*/false);
  if (value.is_discarded()) value = value_text;  // not JSON: a plain string
  setPathValue(document, path, value);
}

}  // namespace amsim::io
