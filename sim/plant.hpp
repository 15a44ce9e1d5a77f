// The true plant as an ODE in x = [xi, xi_dot]:
//   xi_ddot = M(xi)^-1 (u + f(t) - C(xi, xi_dot) xi_dot - G(xi))
// with the control u held constant over the interval being integrated.
#pragma once

#include "sim/disturbance.hpp"
#include "sim/model.hpp"

#include <array>

namespace amsim::sim {

using PlantState = std::array<double, 2 * kDof>;

inline Eigen::Map<const Vec8> positions(const PlantState& x) { return Eigen::Map<const Vec8>(x.data()); }
inline Eigen::Map<const Vec8> velocities(const PlantState& x) {
  return Eigen::Map<const Vec8>(x.data() + kDof);
}

struct PlantSystem {
  const Model& model;
  const Disturbance& disturbance;
  const Vec8& u;

  // The odeint system signature.
  void operator()(const PlantState& x, PlantState& dxdt, double t) const;
};

}  // namespace amsim::sim
