// Describes a controller's gains as data: name, symbol, rule and where the value lives,
// so validation, documentation, JSON and the dashboard all read one table.
#pragma once

#include "control/types.hpp"
#include "sim/core/error.hpp"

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
// each of the 8 coordinates) and `scalar` is set.
template <class Gains>
struct GainField {
  std::string_view name;
  std::string_view symbol;
  std::string_view description;
  GainRule rule;
  Vec8 Gains::*per_coordinate = nullptr;
  double Gains::*scalar = nullptr;
};

inline void checkGainValue(std::string_view name, GainRule rule, double value, int coordinate) {
  auto where = [&] {
    std::string w = "gain '" + std::string(name) + "'";
    if (coordinate >= 0) w += " for coordinate " + std::string(kCoordinateNames[coordinate]);
    return w;
  };
  if (!std::isfinite(value)) throw rangeError(std::string(name), where() + " must be finite");
  if (rule == GainRule::kPositive && !(value > 0.0))
    throw rangeError(std::string(name), where() + " must be > 0, got " + std::to_string(value));
  if (rule == GainRule::kNonNegative && !(value >= 0.0))
    throw rangeError(std::string(name), where() + " must be >= 0, got " + std::to_string(value));
}

// Checks every gain in `gains` against its rule; throws a rangeError naming the first bad one.
template <class Gains, class Table>
void validateGainTable(const Gains& gains, const Table& table) {
  for (const auto& field : table) {
    if (field.per_coordinate) {
      const Vec8& v = gains.*(field.per_coordinate);
      for (int i = 0; i < kDof; ++i) checkGainValue(field.name, field.rule, v[i], i);
    } else {
      checkGainValue(field.name, field.rule, gains.*(field.scalar), -1);
    }
  }
}

}  // namespace amsim::control
