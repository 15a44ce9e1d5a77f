#include "sim/plant.hpp"

namespace amsim::sim {

void PlantSystem::operator()(const PlantState& x, PlantState& dxdt, double t) const {
  VecN xi_ddot;
  const VecN xi = positions(x), xi_dot = velocities(x);
  if (memo)
    model.forwardDynamics(xi, xi_dot, u + memo->at(disturbance, t), xi_ddot);
  else
    model.forwardDynamics(xi, xi_dot, u + disturbance.at(t), xi_ddot);
  dxdt.resize(x.size());
  velocities(dxdt) = xi_ddot;
  positions(dxdt) = xi_dot;
}

}  // namespace amsim::sim
