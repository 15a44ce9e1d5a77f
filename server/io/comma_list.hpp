// A comma-separated list as its items, empty ones included ("a,,b" is three items, "" is
// one empty item), so each caller can say what an empty item means for its own field.
#pragma once

#include <string_view>
#include <vector>

namespace amsim::io {

inline std::vector<std::string_view> splitCommaList(std::string_view list) {
  std::vector<std::string_view> items;
  std::size_t start = 0;
  for (;;) {
    const std::size_t end = list.find(',', start);
    items.push_back(list.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start));
    if (end == std::string_view::npos) return items;
    start = end + 1;
  }
}

}  // namespace amsim::io
