// Conventional sliding mode control (the paper's baseline [21]): linear surface,
// proportional plus sign reaching law, in the nominal model.
#pragma once

#include "control/gains.hpp"
#include "control/types.hpp"

#include <array>

namespace amsim::control {

struct SmcGains {
  Vec8 c = Vec8::Constant(10.0);      // surface slope
  Vec8 kappa = Vec8::Constant(20.0);  // proportional reaching gain
  Vec8 eps = Vec8::Constant(10.0);    // switching gain
};

class Smc {
 public:
  using Gains = SmcGains;

  static const std::array<GainField<Gains>, 3>& gainTable();

  explicit Smc(const Gains& gains = Gains{});

  void setGains(const Gains& gains);
  const Gains& gains() const { return gains_; }
  void reset() {}

  ControlOutput update(const ControlInput& in, double /*dt*/) { return compute(in); }
  ControlOutput compute(const ControlInput& in) const;

 private:
  Gains gains_;
};

}  // namespace amsim::control
