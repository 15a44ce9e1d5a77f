#include "sim/plant.hpp"

namespace amsim::sim {

void PlantSystem::operator()(const PlantState& x, PlantState& dxdt, double t) const {
  dxdt.resize(x.size());
  if (const Model* closed = model.closedFormModel()) {
    // The paper's vehicle on fixed 8-vectors, as the 8-coordinate build did: no run-time
    // sized temporaries in the four stages of every step.
    const Eigen::Map<const Vec8> xi(x.data()), xi_dot(x.data() + kDof);
    const Eigen::Map<const Vec8> u8(u.data());
    const Vec8 force = memo ? Vec8(u8 + Eigen::Map<const Vec8>(memo->at(disturbance, t).data()))
                            : Vec8(u8 + Eigen::Map<const Vec8>(disturbance.at(t).data()));
    Vec8 xi_ddot;
    closed->forwardDynamics(xi, xi_dot, force, xi_ddot);
    Eigen::Map<Vec8>(dxdt.data()) = xi_dot;
    Eigen::Map<Vec8>(dxdt.data() + kDof) = xi_ddot;
    return;
  }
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
