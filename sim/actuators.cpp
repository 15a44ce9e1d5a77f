#include "sim/actuators.hpp"

#include <algorithm>
#include <cmath>

namespace amsim::sim {

bool ActuatorSettings::active() const {
  for (int i = 0; i < limits.size(); ++i)
    if (std::isfinite(limits[i]) || std::isfinite(rate_limits[i]) || time_constants[i] > 0.0) return true;
  return false;
}

Actuators::Actuators(const ActuatorSettings& settings)
    : settings_(settings), output_(VecN::Zero(settings.limits.size())) {}

const VecN& Actuators::apply(const VecN& command, double Ts) {
  for (int i = 0; i < output_.size(); ++i) {
    const double y = output_[i];
    const double tc = settings_.time_constants[i];
    double next = tc > 0.0 ? y + (1.0 - std::exp(-Ts / tc)) * (command[i] - y) : command[i];
    const double rate = settings_.rate_limits[i];
    if (std::isfinite(rate)) {
      const double max_step = rate * Ts;
      next = y + std::clamp(next - y, -max_step, max_step);
      // y + step can round one ulp past the bound; step back so |next - y| <= max_step
      // holds exactly as computed.
      while (std::abs(next - y) > max_step) next = std::nextafter(next, y);
    }
    const double limit = settings_.limits[i];
    if (std::isfinite(limit)) next = std::clamp(next, -limit, limit);
    output_[i] = next;
  }
  return output_;
}

}  // namespace amsim::sim
