// Strict readers for client JSON: each checks the type and range of one value and throws
// amsim::Error (fieldError) with the value's dotted path, the value itself and what was expected.
#pragma once

#include "control/types.hpp"
#include "sim/core/error.hpp"

#include <nlohmann/json.hpp>

#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace amsim::io {

using Json = nlohmann::json;

// "a.b" + "c" -> "a.b.c"; "" + "c" -> "c".
std::string joinPath(const std::string& path, std::string_view key);

// A short rendering of a value for error messages.
std::string showValue(const Json& value);

[[noreturn]] void failField(const std::string& path, const std::string& message,
                            const std::string& code = "invalid_field");

void requireObject(const Json& value, const std::string& path);

// Rejects keys outside `allowed`, suggesting the closest allowed key for a likely typo.
void rejectUnknownKeys(const Json& object, const std::string& path,
                       std::initializer_list<std::string_view> allowed);

// The closest of `candidates` to `key` within a small edit distance, or "".
std::string closestName(std::string_view key, const std::vector<std::string_view>& candidates);

double readNumber(const Json& value, const std::string& path);
bool readBool(const Json& value, const std::string& path);
std::string readString(const Json& value, const std::string& path);
long long readInteger(const Json& value, const std::string& path);

// A per-coordinate vector of base.size() values: a number (every coordinate), an array of
// one value per coordinate, or an object patching `base` by coordinate name (the vehicle's
// `names`, "x".."psi", or positionally "q1", "q2", ...) or index ("7").
// `none`: when given, null (the whole value or one element) means that value, e.g. no
// limit (infinity) for an actuator bound.
VecN readCoordinates(const VecN& base, const Json& value, const std::string& path,
                     std::optional<double> none = std::nullopt, const std::vector<std::string>& names = {});
// A 3-vector: an array of 3 numbers, or an object patching `base` by index or x/y/z.
Vec3 readVec3(const Vec3& base, const Json& value, const std::string& path);

// The index of coordinate `key` among `coordinates` (a name in `names`, a positional name
// or an index); -1 when none.
int coordinateIndex(std::string_view key, int coordinates = kDof, const std::vector<std::string>& names = {});

// Per-coordinate values as JSON: one number when all are equal, else an array.
Json compactCoordinates(const VecN& v);
Json coordinateArray(const VecN& v);
Json vec3Array(const Vec3& v);

}  // namespace amsim::io
