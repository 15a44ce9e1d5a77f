#include "server/engine/session_list.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace amsim::engine {

using nlohmann::json;

bool listedBefore(const ListPosition& a, const ListPosition& b, bool newest_first) {
  if (a.created_at != b.created_at) return newest_first ? a.created_at > b.created_at : a.created_at < b.created_at;
  // std::string compares bytes as unsigned char, like SQLite's BINARY collation.
  return newest_first ? a.id > b.id : a.id < b.id;
}

ListPosition listPosition(const json& brief) { return {brief.value("created_at", 0.0), brief.value("id", "")}; }

std::string lowerAscii(std::string text) {
  for (auto& c : text)
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  return text;
}

bool passesFilter(const json& brief, const SessionFilter& filter) {
  if (!filter.states.empty()) {
    const std::string state = brief.value("state", "");
    if (std::find(filter.states.begin(), filter.states.end(), state) == filter.states.end()) return false;
  }
  if (!filter.controller.empty() && brief.value("controller", "") != filter.controller) return false;
  const std::string scenario = brief.value("scenario_name", "");
  if (!filter.scenario.empty() && scenario != filter.scenario) return false;
  if (!filter.text.empty() && lowerAscii(brief.value("id", "")).find(filter.text) == std::string::npos &&
      lowerAscii(scenario).find(filter.text) == std::string::npos)
    return false;
  return true;
}

// A cursor is the hex of "<created_at>\n<id>": opaque to clients, safe in a query string
// whatever the id holds, and exact (%.17g gives the double back bit for bit).
std::string encodeCursor(const ListPosition& position) {
  char number[32];
  std::snprintf(number, sizeof number, "%.17g", position.created_at);
  const std::string plain = std::string(number) + "\n" + position.id;
  static const char* hex = "0123456789abcdef";
  std::string out;
  out.reserve(plain.size() * 2);
  for (unsigned char c : plain) {
    out += hex[c >> 4];
    out += hex[c & 15];
  }
  return out;
}

std::optional<ListPosition> decodeCursor(const std::string& cursor) {
  if (cursor.empty() || cursor.size() % 2 != 0) return std::nullopt;
  auto nibble = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    return -1;
  };
  std::string plain;
  for (std::size_t i = 0; i < cursor.size(); i += 2) {
    const int high = nibble(cursor[i]), low = nibble(cursor[i + 1]);
    if (high < 0 || low < 0) return std::nullopt;
    plain += static_cast<char>(high * 16 + low);
  }
  const auto newline = plain.find('\n');
  if (newline == std::string::npos || newline == 0 || newline + 1 == plain.size()) return std::nullopt;
  const std::string number = plain.substr(0, newline);
  char* end = nullptr;
  const double created_at = std::strtod(number.c_str(), &end);
  if (end != number.c_str() + number.size() || !std::isfinite(created_at)) return std::nullopt;
  return ListPosition{created_at, plain.substr(newline + 1)};
}

}  // namespace amsim::engine
