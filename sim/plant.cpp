#include "sim/plant.hpp"

#include <Eigen/Cholesky>

namespace amsim::sim {

void PlantSystem::derivative(const PlantState& x, const Dynamics& dyn, double t,
                             PlantState& dxdt) const {
  const Vec8 rhs = u + disturbance.at(t) - dyn.C_xidot - dyn.G;
  Eigen::Map<Vec8>(dxdt.data()) = velocities(x);
  Eigen::Map<Vec8>(dxdt.data() + kDof) = dyn.M.llt().solve(rhs);
}

void PlantSystem::operator()(const PlantState& x, PlantState& dxdt, double t) const {
  Dynamics dyn;
  model.evaluate(positions(x), velocities(x), dyn);
  derivative(x, dyn, t, dxdt);
}

}  // namespace amsim::sim
