#include "control/observer.hpp"

#include "sim/core/error.hpp"
#include "sim/core/spd_solve.hpp"

#include <cmath>
#include <string>

namespace amsim::control {

DisturbanceObserver::DisturbanceObserver(const Vec8& Y) : Y_(Y) {
  for (int i = 0; i < kDof; ++i) {
    if (!std::isfinite(Y[i]) || !(Y[i] > 0.0))
      throw fieldError("Y", "observer gain Y for coordinate " + std::string(kCoordinateNames[i]) +
                                " must be finite and > 0, got " + std::to_string(Y[i]),
                       "out_of_range");
  }
}

Vec8 DisturbanceObserver::gainForBandwidth(const Mat8& M0, double w_obs) {
  if (!std::isfinite(w_obs) || !(w_obs > 0.0))
    throw fieldError("bandwidth",
                     "observer bandwidth w_obs must be finite and > 0, got " + std::to_string(w_obs),
                     "out_of_range");
  return w_obs * M0.diagonal();
}

void DisturbanceObserver::reset(const Vec8& xi_dot) { z_ = -Y_.cwiseProduct(xi_dot); }

void DisturbanceObserver::update(const Vec8& xi_dot, const NominalDynamics& nominal,
                                 const Vec8& u_applied, double dt) {
  update(xi_dot, nominal, u_applied, dt,
         [&](const Vec8& rhs, Vec8& x) { solveSpd<kDof>(nominal.M, rhs, x); });
}

}  // namespace amsim::control
