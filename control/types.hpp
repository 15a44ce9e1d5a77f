// What a control law reads and returns at one sample instant: the laws' interface, which
// the simulation fills in and calls.
#pragma once

#include "sim/core/types.hpp"

namespace amsim::control {

// How a law's reaching term is sampled (docs/model.md, "The implicit discretization").
// kExplicit: the law as printed, evaluated at the current sample (the default). kImplicit:
// the reaching law s_dot = -R(s), whose discontinuous or fractional-power part is not
// Lipschitz or whose gain times the sample period is far above one, is evaluated at the
// next sample: R(x) with x solving x + h R(x) = s (backward Euler in s), per coordinate.
enum class Discretization { kExplicit, kImplicit };

// The nominal model's terms at the current state, as the controller believes them:
// M0(xi), C0(xi, xi_dot) xi_dot and G0(xi). The caller evaluates them; controllers never
// see the true plant.
struct NominalDynamics {
  Mat8 M = Mat8::Identity();
  Vec8 C_xidot = Vec8::Zero();
  Vec8 G = Vec8::Zero();
};

// Everything a controller reads at one sample instant.
struct ControlInput {
  Vec8 xi = Vec8::Zero();
  Vec8 xi_dot = Vec8::Zero();
  ReferencePoint ref;
  NominalDynamics nominal;
};

// What a controller returns: the generalized force before disturbance compensation
// (tau), its sliding variables and its adaptive gains (zeros for fixed-gain laws).
struct ControlOutput {
  Vec8 tau = Vec8::Zero();
  Vec8 s = Vec8::Zero();
  Vec3 c_hat = Vec3::Zero();
};

}  // namespace amsim::control
