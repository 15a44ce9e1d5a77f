#include "control/observer.hpp"

#include "sim/core/error.hpp"
#include "sim/core/spd_solve.hpp"

#include <cmath>
#include <string>

namespace amsim::control {

DisturbanceObserver::DisturbanceObserver(const VecN& Y) : Y_(Y), z_(VecN::Zero(Y.size())) {
  for (int i = 0; i < Y.size(); ++i) {
    if (!std::isfinite(Y[i]) || !(Y[i] > 0.0))
      throw fieldError("Y", "observer gain Y for coordinate " + coordinateLabel(i) +
                                " must be finite and > 0, got " + std::to_string(Y[i]),
                       "out_of_range");
  }
}

VecN DisturbanceObserver::gainForBandwidth(const MatN& M0, double w_obs) {
  if (!std::isfinite(w_obs) || !(w_obs > 0.0))
    throw fieldError("bandwidth",
                     "observer bandwidth w_obs must be finite and > 0, got " + std::to_string(w_obs),
                     "out_of_range");
  return w_obs * M0.diagonal();
}

void DisturbanceObserver::reset(const VecN& xi_dot) { z_ = -Y_.cwiseProduct(xi_dot); }

void DisturbanceObserver::update(const VecN& xi_dot, const NominalDynamics& nominal,
                                 const VecN& u_applied, double dt) {
  update(xi_dot, nominal, u_applied, dt,
         [&](const VecN& rhs, VecN& x) { solveSpd(nominal.M, rhs, x); });
}

}  // namespace amsim::control
