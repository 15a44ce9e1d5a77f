// Nonsingular fast terminal sliding mode control (the paper's baseline [20], Yang & Yang
// form), computed in the nominal model, with fixed gains.
#pragma once

#include "control/gains.hpp"
#include "control/types.hpp"

#include <array>

namespace amsim::control {

// Per-coordinate gains have one value per coordinate (6 + n; the defaults are the paper's 8).
struct NftsmcGains {
  VecN alpha = VecN::Constant(kDof, 1.0);  // weight of the |e|^gamma term is 1/alpha
  VecN beta = VecN::Constant(kDof, 1.0);   // weight of the |e_dot|^(p/q) term is 1/beta
  VecN gamma = VecN::Constant(kDof, 2.0);  // fast exponent on e, > 1
  VecN p = VecN::Constant(kDof, 5.0);      // terminal exponent numerator, 1 < p/q < 2
  VecN q = VecN::Constant(kDof, 3.0);      // terminal exponent denominator
  VecN mu1 = VecN::Constant(kDof, 50.0);   // linear reaching gain
  VecN mu2 = VecN::Constant(kDof, 10.0);   // power reaching gain (not printed in the paper)
  VecN kappa = VecN::Constant(kDof, 0.3);  // power reaching exponent, 0 < kappa < 1
};

class Nftsmc {
 public:
  using Gains = NftsmcGains;

  static const std::array<GainField<Gains>, 8>& gainTable();

  // Throws a rangeError (path: the gain's name) for a non-finite or non-positive gain,
  // p/q outside (1, 2), gamma <= 1 or kappa outside (0, 1).
  explicit Nftsmc(const Gains& gains = Gains{},
                  Discretization discretization = Discretization::kExplicit);

  void setGains(const Gains& gains);
  const Gains& gains() const { return gains_; }
  void reset() {}

  Discretization discretization() const { return discretization_; }

  ControlOutput update(const ControlInput& in, double dt) { return compute(in, dt); }
  // The explicit law (the paper's); compute(in, dt) applies the law's discretization for a
  // sample period dt.
  ControlOutput compute(const ControlInput& in) const { return evaluate(in, 0.0, false); }
  ControlOutput compute(const ControlInput& in, double dt) const {
    return evaluate(in, dt, discretization_ == Discretization::kImplicit);
  }

 private:
  ControlOutput evaluate(const ControlInput& in, double dt, bool implicit) const;

  Gains gains_;
  Discretization discretization_;
};

}  // namespace amsim::control
