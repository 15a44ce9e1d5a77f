// Nonlinear disturbance observer (Chen 2000 form, the paper's eqs. 40-45):
//   z_dot = -L z + L (C0 xi_dot + G0 - u - p(xi_dot)),  f_hat = z + p(xi_dot),
//   p(xi_dot) = Y xi_dot,  L = Y M0^-1,
// so that f_hat_dot = L (f - f_hat) when the nominal model is exact. Y is a constant
// positive diagonal matrix.
#pragma once

#include "control/types.hpp"

namespace amsim::control {

class DisturbanceObserver {
 public:
  // Y: the diagonal of the observer gain matrix, one entry per coordinate (6 + n); throws an Error (path "Y") unless every entry is
  // finite and > 0.
  explicit DisturbanceObserver(const VecN& Y = VecN::Ones(kDof));

  // A diagonal Y giving the observer bandwidth w_obs on every coordinate at a state where
  // the nominal inertia is M0: Y = w_obs diag(M0).
  static VecN gainForBandwidth(const MatN& M0, double w_obs);

  // Starts with f_hat = 0 at the given velocity.
  void reset(const VecN& xi_dot);

  VecN estimate(const VecN& xi_dot) const { return z_ + Y_.cwiseProduct(xi_dot); }

  // Advances z over the sample period dt (forward Euler) with the force u that was
  // applied during it.
  void update(const VecN& xi_dot, const NominalDynamics& nominal, const VecN& u_applied,
              double dt);
  // The same update with M0^-1 applied by the caller, solve_M0(rhs, x) setting
  // x = M0^-1 rhs: for a caller that solves with M0 more cheaply than a dense 8x8
  // Cholesky (the simulation, by the model's structure).
  template <class SolveM0>
  void update(const VecN& xi_dot, const NominalDynamics& nominal, const VecN& u_applied,
              double dt, SolveM0&& solve_M0) {
    // z_dot = Y M0^-1 (C0 xi_dot + G0 - u - f_hat), the same law with L factored.
    const VecN residual = nominal.C_xidot + nominal.G - u_applied - estimate(xi_dot);
    VecN w(residual.size());
    solve_M0(residual, w);
    z_ += dt * Y_.cwiseProduct(w);
  }

  const VecN& gain() const { return Y_; }
  const VecN& internalState() const { return z_; }

 private:
  VecN Y_;
  VecN z_;
};

}  // namespace amsim::control
