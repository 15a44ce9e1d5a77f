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
// Sized 6 + n like the vehicle (the defaults are the paper's 8).
struct NominalDynamics {
  MatN M = MatN::Identity(kDof, kDof);
  VecN C_xidot = VecN::Zero(kDof);
  VecN G = VecN::Zero(kDof);
};

// Everything a controller reads at one sample instant.
struct ControlInput {
  VecN xi = VecN::Zero(kDof);
  VecN xi_dot = VecN::Zero(kDof);
  ReferencePoint ref;
  NominalDynamics nominal;
};

// What a controller returns: the generalized force before disturbance compensation
// (tau), its sliding variables and its adaptive gains (zeros for fixed-gain laws).
struct ControlOutput {
  VecN tau = VecN::Zero(kDof);
  VecN s = VecN::Zero(kDof);
  Vec3 c_hat = Vec3::Zero();
};

}  // namespace amsim::control
