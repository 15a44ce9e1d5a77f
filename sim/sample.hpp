// One recorded instant of a run: the state at time t, the reference there, and the
// control that is applied (held) from t until the next sample.
#pragma once

#include "sim/core/types.hpp"

#include <cstdint>

namespace amsim::sim {

struct Sample {
  std::uint64_t step = 0;  // integration steps taken to reach t
  double t = 0.0;          // s
  Vec8 xi = Vec8::Zero();
  Vec8 xi_dot = Vec8::Zero();
  Vec8 xi_ref = Vec8::Zero();
  Vec8 e = Vec8::Zero();      // xi - xi_ref
  Vec8 u = Vec8::Zero();      // applied generalized force (tau - f_hat with the observer)
  Vec8 f_hat = Vec8::Zero();  // observer estimate (zeros without an observer)
  Vec8 f = Vec8::Zero();      // the true external disturbance at t
  Vec8 s = Vec8::Zero();      // sliding variables
  Vec3 c_hat = Vec3::Zero();  // adaptive gains c1, c2, c3 (ANFTSMC; zeros otherwise)
};

}  // namespace amsim::sim
