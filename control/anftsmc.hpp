// Adaptive nonsingular fast terminal sliding mode control (Xu et al. 2023, eqs. 46-57),
// computed in the nominal model. Disturbance compensation (u = tau - f_hat) is applied by
// the caller with the observer's estimate, so this class stays a pure control law.
#pragma once

#include "control/gains.hpp"
#include "control/types.hpp"

#include <array>

namespace amsim::control {

// Per-coordinate gains have one value per coordinate (6 + n; the defaults are the paper's 8).
struct AnftsmcGains {
  VecN alpha = VecN::Constant(kDof, 20.0);  // linear surface gain
  VecN beta = VecN::Constant(kDof, 16.0);   // terminal surface gain
  VecN a = VecN::Constant(kDof, 5.0);       // exponent numerator, r = a / b
  VecN b = VecN::Constant(kDof, 15.0);      // exponent denominator
  VecN k = VecN::Constant(kDof, 50.0);      // proportional reaching gain
  VecN l = VecN::Constant(kDof, 0.5);       // boundary-layer width of sat_l
  double L1 = 0.001;                  // adaptation rate of c1
  double L2 = 0.001;                  // adaptation rate of c2
  double L3 = 0.001;                  // adaptation rate of c3
};

class Anftsmc {
 public:
  using Gains = AnftsmcGains;

  static const std::array<GainField<Gains>, 9>& gainTable();

  // Throws a rangeError (path: the gain's name) when a gain is non-finite or breaks its rule.
  explicit Anftsmc(const Gains& gains = Gains{},
                   Discretization discretization = Discretization::kExplicit);

  void setGains(const Gains& gains);
  const Gains& gains() const { return gains_; }
  Discretization discretization() const { return discretization_; }

  // Adaptive gains back to c(0) = 0.
  void reset() { c_hat_.setZero(); }
  const Vec3& adaptiveGains() const { return c_hat_; }

  // The law at this sample, then the adaptive gains advanced over the sample period dt
  // (forward Euler: the controller is a sampled system with zero-order hold).
  ControlOutput update(const ControlInput& in, double dt);

  // The law alone, with the current adaptive gains; no state changes. The explicit law
  // (the paper's); compute(in, dt) applies the law's discretization for a sample period dt.
  ControlOutput compute(const ControlInput& in) const;
  ControlOutput compute(const ControlInput& in, double dt) const;

 private:
  ControlOutput evaluate(const ControlInput& in, double dt, bool implicit) const;
  // The law at compile-time size N (control/math.hpp, CoordVector).
  template <int N>
  ControlOutput evaluateAt(const ControlInput& in, double dt, bool implicit) const;

  Gains gains_;
  Discretization discretization_;
  VecN r_;  // a / b, cached when gains change
  Vec3 c_hat_ = Vec3::Zero();
};

}  // namespace amsim::control
