// One recorded instant of a run: the state at time t, the reference there, and the
// control that is applied (held) from t until the next sample. Every per-coordinate vector
// has the vehicle's 6 + n entries (8 by default, the paper's).
#pragma once

#include "sim/core/types.hpp"

#include <cstdint>

namespace amsim::sim {

struct Sample {
  std::uint64_t step = 0;  // integration steps taken to reach t
  double t = 0.0;          // s
  VecN xi = VecN::Zero(kDof);
  VecN xi_dot = VecN::Zero(kDof);
  VecN xi_ref = VecN::Zero(kDof);
  VecN e = VecN::Zero(kDof);      // xi - xi_ref
  VecN u = VecN::Zero(kDof);      // applied generalized force (tau - f_hat with the observer)
  VecN f_hat = VecN::Zero(kDof);  // observer estimate (zeros without an observer)
  VecN f = VecN::Zero(kDof);      // the true external disturbance at t
  VecN s = VecN::Zero(kDof);      // sliding variables
  Vec3 c_hat = Vec3::Zero();  // adaptive gains c1, c2, c3 (ANFTSMC; zeros otherwise)
};

}  // namespace amsim::sim
