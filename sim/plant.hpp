// The true plant as an ODE in x = [xi, xi_dot]:
//   xi_ddot = M(xi)^-1 (u + f(t) - C(xi, xi_dot) xi_dot - G(xi))
// with the control u held constant over the interval being integrated.
#pragma once

#include "sim/disturbance.hpp"
#include "sim/model.hpp"

#include <array>
#include <limits>

namespace amsim::sim {

using PlantState = std::array<double, 2 * kDof>;

inline Eigen::Map<const Vec8> positions(const PlantState& x) { return Eigen::Map<const Vec8>(x.data()); }
inline Eigen::Map<const Vec8> velocities(const PlantState& x) {
  return Eigen::Map<const Vec8>(x.data() + kDof);
}

// The disturbance at the last time it was evaluated. RK4 evaluates it twice at an
// interval's midpoint, and the sample at the interval's end is where its last stage was;
// f(t) is a function of time only, so a repeated time reuses the value. Whoever changes
// the disturbance calls forget().
struct DisturbanceMemo {
  double t = std::numeric_limits<double>::quiet_NaN();
  Vec8 f = Vec8::Zero();

  const Vec8& at(const Disturbance& disturbance, double time) {
    if (time != t) {
      f = disturbance.at(time);
      t = time;
    }
    return f;
  }
  void forget() { t = std::numeric_limits<double>::quiet_NaN(); }
};

struct PlantSystem {
  const Model& model;
  const Disturbance& disturbance;
  const Vec8& u;
  DisturbanceMemo* memo = nullptr;  // optional: reuse f(t) at repeated stage times

  // The odeint system signature.
  void operator()(const PlantState& x, PlantState& dxdt, double t) const;
};

}  // namespace amsim::sim
