#include "server/io/json_read.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <vector>

namespace amsim::io {

std::string joinPath(const std::string& path, std::string_view key) {
  if (path.empty()) return std::string(key);
  return path + "." + std::string(key);
}

std::string showValue(const Json& value) {
  std::string text = value.dump();
  if (text.size() > 60) text = text.substr(0, 57) + "...";
  return text;
}

void failField(const std::string& path, const std::string& message, const std::string& code) {
  throw fieldError(path, path.empty() ? message : path + ": " + message, code);
}

namespace {

const char* typeName(const Json& v) {
  if (v.is_null()) return "null";
  if (v.is_boolean()) return "a boolean";
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_array()) return "an array";
  return "an object";
}

std::size_t editDistance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      const bool same = std::tolower(a[i - 1]) == std::tolower(b[j - 1]);
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (same ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

}  // namespace

void requireObject(const Json& value, const std::string& path) {
  if (!value.is_object())
    failField(path, std::string("expected an object, got ") + typeName(value) + " " + showValue(value),
              "invalid_type");
}

std::string closestName(std::string_view key, const std::vector<std::string_view>& candidates) {
  std::string best;
  std::size_t best_distance = 3;  // at most two edits count as a typo
  for (std::string_view c : candidates) {
    const std::size_t d = editDistance(key, c);
    if (d < best_distance) best_distance = d, best = std::string(c);
  }
  return best;
}

void rejectUnknownKeys(const Json& object, const std::string& path,
                       std::initializer_list<std::string_view> allowed) {
  for (const auto& [key, value] : object.items()) {
    if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) continue;
    std::string message = "unknown field '" + key + "'";
    const std::string guess = closestName(key, std::vector<std::string_view>(allowed));
    if (!guess.empty()) message += " (did you mean '" + guess + "'?)";
    std::string list;
    for (std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
    message += "; expected one of: " + list;
    failField(joinPath(path, key), message, "unknown_field");
  }
}

double readNumber(const Json& value, const std::string& path) {
  if (!value.is_number())
    failField(path, std::string("expected a number, got ") + typeName(value) + " " + showValue(value),
              "invalid_type");
  const double v = value.get<double>();
  if (!std::isfinite(v)) failField(path, "expected a finite number, got " + showValue(value), "out_of_range");
  return v;
}

bool readBool(const Json& value, const std::string& path) {
  if (!value.is_boolean())
    failField(path, std::string("expected true or false, got ") + typeName(value) + " " + showValue(value),
              "invalid_type");
  return value.get<bool>();
}

std::string readString(const Json& value, const std::string& path) {
  if (!value.is_string())
    failField(path, std::string("expected a string, got ") + typeName(value) + " " + showValue(value),
              "invalid_type");
  return value.get<std::string>();
}

long long readInteger(const Json& value, const std::string& path) {
  const double v = readNumber(value, path);
  if (v != std::floor(v) || std::abs(v) > 9.0e15)
    failField(path, "expected a whole number, got " + showValue(value), "invalid_type");
  return static_cast<long long>(v);
}

int coordinateIndex(std::string_view key, int coordinates, const std::vector<std::string>& names) {
  for (int i = 0; i < static_cast<int>(names.size()) && i < coordinates; ++i)
    if (names[i] == key) return i;
  for (int i = 0; i < coordinates; ++i)
    if (coordinateLabel(i) == key) return i;
  int index = -1;
  const auto [ptr, ec] = std::from_chars(key.data(), key.data() + key.size(), index);
  if (ec == std::errc() && ptr == key.data() + key.size() && index >= 0 && index < coordinates) return index;
  return -1;
}

namespace {

// "x, y, z, phi, theta, psi, q1, q2" for the coordinates' names (positional when none given).
std::string coordinateList(int coordinates, const std::vector<std::string>& names) {
  std::string out;
  for (int i = 0; i < coordinates; ++i)
    out += (i ? ", " : "") + (i < static_cast<int>(names.size()) ? names[i] : coordinateLabel(i));
  return out;
}

}  // namespace

VecN readCoordinates(const VecN& base, const Json& value, const std::string& path, std::optional<double> none,
                     const std::vector<std::string>& names) {
  // With `none`, null stands for that value, for the whole vector or for one element.
  const int n = static_cast<int>(base.size());
  auto element = [&](const Json& v, const std::string& p) { return none && v.is_null() ? *none : readNumber(v, p); };
  if (none && value.is_null()) return VecN::Constant(n, *none);
  if (value.is_number()) return VecN::Constant(n, readNumber(value, path));
  const char* what = none ? "input" : "coordinate";
  VecN out = base;
  if (value.is_array()) {
    if (value.size() != static_cast<std::size_t>(n))
      failField(path, "expected " + std::to_string(n) + (none ? " values (" : " numbers (") + coordinateList(n, names) +
                          (none ? "; null for none)" : ")") + ", got an array of " + std::to_string(value.size()),
                "invalid_length");
    for (int i = 0; i < n; ++i) out[i] = element(value[i], joinPath(path, std::to_string(i)));
    return out;
  }
  if (value.is_object()) {
    for (const auto& [key, v] : value.items()) {
      const int i = coordinateIndex(key, n, names);
      if (i < 0)
        failField(joinPath(path, key), "unknown " + std::string(what) + " '" + key + "'; expected " +
                                           coordinateList(n, names) + " or 0-" + std::to_string(n - 1),
                  "unknown_field");
      out[i] = element(v, joinPath(path, key));
    }
    return out;
  }
  failField(path, std::string(none ? "expected null, a number, an array of " : "expected a number, an array of ") +
                      std::to_string(n) + (none ? " numbers (or nulls)" : " numbers") +
                      " or an object keyed by coordinate, got " + typeName(value) + " " + showValue(value),
            "invalid_type");
}

Vec3 readVec3(const Vec3& base, const Json& value, const std::string& path) {
  Vec3 out = base;
  if (value.is_array()) {
    if (value.size() != 3)
      failField(path, "expected 3 numbers, got an array of " + std::to_string(value.size()), "invalid_length");
    for (int i = 0; i < 3; ++i) out[i] = readNumber(value[i], joinPath(path, std::to_string(i)));
    return out;
  }
  if (value.is_object()) {
    for (const auto& [key, v] : value.items()) {
      int i = -1;
      if (key == "0" || key == "x") i = 0;
      if (key == "1" || key == "y") i = 1;
      if (key == "2" || key == "z") i = 2;
      if (i < 0) failField(joinPath(path, key), "unknown component '" + key + "'; expected 0, 1, 2 (or x, y, z)", "unknown_field");
      out[i] = readNumber(v, joinPath(path, key));
    }
    return out;
  }
  failField(path, std::string("expected an array of 3 numbers, got ") + typeName(value) + " " + showValue(value),
            "invalid_type");
}

Json coordinateArray(const VecN& v) {
  Json out = Json::array();
  for (int i = 0; i < v.size(); ++i) out.push_back(v[i]);
  return out;
}

Json vec3Array(const Vec3& v) { return Json::array({v[0], v[1], v[2]}); }

Json compactCoordinates(const VecN& v) {
  if ((v.array() == v[0]).all()) return v[0];
  return coordinateArray(v);
}

}  // namespace amsim::io
