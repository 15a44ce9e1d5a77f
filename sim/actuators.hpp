// What stands between the law's output and the plant on a real vehicle: each input's
// first-order lag (rotor and servo dynamics), its rate limit and its saturation. With no
// limits and no lag (the default) the stage is skipped and the law's output is applied
// unchanged, bit for bit.
//
// Per control instant, with y the output held over the previous sample period Ts and c
// the law's new command, for each input i:
//   lagged    = y + (1 - exp(-Ts / time_constant)) (c - y)   (c when time_constant = 0)
//   limited   = y + clamp(lagged - y, -rate_limit Ts, rate_limit Ts)
//   y_new     = clamp(limited, -limit, limit)
// The lag is the exact response of dy/dt = (c - y)/time_constant to c held over Ts; the
// saturation comes last because it bounds what the actuator can deliver. Clamping towards
// an interval that holds y keeps the step within the rate limit, so both limits hold
// exactly (as computed in floating point: |y_new| <= limit and |y_new - y| <= rate Ts) on
// the output. The output starts at zero (rotors and servos at rest).
#pragma once

#include "sim/core/types.hpp"

#include <limits>

namespace amsim::sim {

struct ActuatorSettings {
  // One entry per coordinate (6 + n; the defaults are the paper's 8): N for x, y, z and
  // prismatic joints; N m for phi, theta, psi and revolute joints. Infinity = no limit.
  VecN limits = VecN::Constant(kDof, std::numeric_limits<double>::infinity());
  // N/s or N m/s. Infinity = no limit.
  VecN rate_limits = VecN::Constant(kDof, std::numeric_limits<double>::infinity());
  // s. Zero = no lag.
  VecN time_constants = VecN::Zero(kDof);

  // False when the stage would change nothing, so the simulation skips it.
  bool active() const;
};

class Actuators {
 public:
  explicit Actuators(const ActuatorSettings& settings);

  void reset() { output_.setZero(); }
  // The output over the next sample period Ts for the law's command.
  const VecN& apply(const VecN& command, double Ts);
  const VecN& output() const { return output_; }

 private:
  ActuatorSettings settings_;
  VecN output_;
};

}  // namespace amsim::sim
