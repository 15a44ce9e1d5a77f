// Describes a controller's gains as data: name, symbol, rule and where the value lives,
// so validation, documentation, JSON and the dashboard all read one table.
#pragma once

#include "control/types.hpp"
#include "sim/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <string_view>

namespace amsim::control {

// What values a gain accepts.
enum class GainRule { kPositive, kNonNegative };

// A gain that breaks its rule is reported as a rangeError whose path is the gain's name as
// in the table ("k"); a caller that knows where the gains came from roots it with
// Error::under("controller.gains").

// One gain of a controller's Gains struct. Exactly one of `per_coordinate` (a value for
// each coordinate, 6 + n) and `scalar` is set.
template <class Gains>
struct GainField {
  std::string_view name;
  std::string_view symbol;
  std::string_view description;
  GainRule rule;
  VecN Gains::*per_coordinate = nullptr;
  double Gains::*scalar = nullptr;
};

inline void checkGainValue(std::string_view name, GainRule rule, double value, int coordinate) {
  auto where = [&] {
    std::string w = "gain '" + std::string(name) + "'";
    if (coordinate >= 0) w += " for coordinate " + coordinateLabel(coordinate);
    return w;
  };
  if (!std::isfinite(value)) throw rangeError(std::string(name), where() + " must be finite");
  if (rule == GainRule::kPositive && !(value > 0.0))
    throw rangeError(std::string(name), where() + " must be > 0, got " + std::to_string(value));
  if (rule == GainRule::kNonNegative && !(value >= 0.0))
    throw rangeError(std::string(name), where() + " must be >= 0, got " + std::to_string(value));
}

// Checks every gain in `gains` against its rule, and that every per-coordinate gain has
// one value per coordinate (the first one's count, between 6 and kMaxCoordinates); throws
// a rangeError naming the first bad one.
template <class Gains, class Table>
void validateGainTable(const Gains& gains, const Table& table) {
  Eigen::Index coordinates = -1;
  for (const auto& field : table) {
    if (field.per_coordinate) {
      const VecN& v = gains.*(field.per_coordinate);
      if (coordinates < 0) coordinates = v.size();
      if (v.size() != coordinates || v.size() < kBaseCoordinates)
        throw rangeError(std::string(field.name), "gain '" + std::string(field.name) + "' has " +
                                                      std::to_string(v.size()) + " values, expected " +
                                                      std::to_string(std::max<Eigen::Index>(coordinates, kBaseCoordinates)) +
                                                      " (one per coordinate)");
      for (int i = 0; i < v.size(); ++i) checkGainValue(field.name, field.rule, v[i], i);
    } else {
      checkGainValue(field.name, field.rule, gains.*(field.scalar), -1);
    }
  }
}

// The gains resized for a vehicle of `coordinates` coordinates by the project's rule
// (docs/model.md, "Gains for any vehicle"): the six base coordinates keep their values, and
// arm coordinate k takes the value given for it or, beyond the last one given, the last
// arm coordinate's (the paper's q2 gains carry to q3, q4, ...); a vector with more values
// than coordinates is cut. Scalars are kept.
template <class Gains, class Table>
Gains gainsForCoordinates(Gains gains, const Table& table, int coordinates) {
  for (const auto& field : table) {
    if (!field.per_coordinate) continue;
    VecN& v = gains.*(field.per_coordinate);
    const int given = static_cast<int>(v.size());
    if (given == coordinates || given == 0) continue;
    VecN resized(coordinates);
    for (int i = 0; i < coordinates; ++i) resized[i] = v[std::min(i, given - 1)];
    v = resized;
  }
  return gains;
}

}  // namespace amsim::control
