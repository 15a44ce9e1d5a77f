#include "sim/plant.hpp"


namespace amsim::sim {

void PlantSystem::operator()(const PlantState& x, PlantState& dxdt, double t) const {
  Vec8 xi_ddot;
  if (memo)
    model.forwardDynamics(positions(x), velocities(x), u + memo->at(disturbance, t), xi_ddot);
  else
    model.forwardDynamics(positions(x), velocities(x), u + disturbance.at(t), xi_ddot);
  Eigen::Map<Vec8>(dxdt.data()) = velocities(x);
  Eigen::Map<Vec8>(dxdt.data() + kDof) = xi_ddot;
}

}  // namespace amsim::sim
