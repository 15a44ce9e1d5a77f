// Conventional sliding mode control (the paper's baseline [21]): linear surface,
// proportional plus sign reaching law, in the nominal model.
#pragma once

#include "control/gains.hpp"
#include "control/types.hpp"

#include <array>

namespace amsim::control {

// Per-coordinate gains have one value per coordinate (6 + n; the defaults are the paper's 8).
struct SmcGains {
  VecN c = VecN::Constant(kDof, 10.0);      // surface slope
  VecN kappa = VecN::Constant(kDof, 20.0);  // proportional reaching gain
  VecN eps = VecN::Constant(kDof, 10.0);    // switching gain
};

class Smc {
 public:
  using Gains = SmcGains;

  static const std::array<GainField<Gains>, 3>& gainTable();

  explicit Smc(const Gains& gains = Gains{},
               Discretization discretization = Discretization::kExplicit);

  void setGains(const Gains& gains);
  const Gains& gains() const { return gains_; }
  void reset() {}

  Discretization discretization() const { return discretization_; }

  ControlOutput update(const ControlInput& in, double dt) { return compute(in, dt); }
  // The explicit law (the paper's); compute(in, dt) applies the law's discretization for a
  // sample period dt.
  ControlOutput compute(const ControlInput& in) const;
  ControlOutput compute(const ControlInput& in, double dt) const {
    return discretization_ == Discretization::kImplicit ? computeImplicit(in, dt) : compute(in);
  }

 private:
  ControlOutput computeImplicit(const ControlInput& in, double dt) const;

  Gains gains_;
  Discretization discretization_;
};

}  // namespace amsim::control
