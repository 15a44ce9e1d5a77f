#include "sim/integrator.hpp"

#include <algorithm>
#include <cmath>
#include <functional>

namespace amsim::sim {

namespace odeint = boost::numeric::odeint;

PlantIntegrator::PlantIntegrator(const IntegratorSettings& settings)
    : settings_(settings),
      dopri5_(Dopri5::error_checker_type(settings.atol, settings.rtol)) {}

bool PlantIntegrator::advance(const PlantSystem& system, PlantState& x,
                              const PlantState& dxdt0, double t, double dt) {
  if (settings_.type == IntegratorType::kRk4) {
    rk4_.do_step(std::cref(system), x, dxdt0, t, dt);
    last_substeps_ = 1;
    return true;
  }
  // Dormand-Prince: the control changes at every interval, so the first-same-as-last
  // derivative is taken fresh from dxdt0 rather than carried over.
  const double t_end = t + dt;
  PlantState dxdt = dxdt0;
  double h = h_ > 0.0 ? std::min(h_, dt) : dt;
  int substeps = 0;
  while (t < t_end) {
    const double remaining = t_end - t;
    // Land exactly on t_end; a last sliver shorter than a rounding error is absorbed.
    if (remaining <= 1e-12 * std::max(1.0, std::abs(t_end))) break;
    double trial = std::min(h, remaining);
    const bool last = trial == remaining;
    double t_try = t;
    odeint::controlled_step_result result =
        dopri5_.try_step(std::cref(system), x, dxdt, t_try, trial);
    if (++substeps > settings_.max_substeps || !std::isfinite(trial) || trial < 1e-14 * dt) {
      last_substeps_ = substeps;
      return false;
    }
    if (result == odeint::success) {
      t = last ? t_end : t_try;
      h = trial;  // odeint has already proposed the next step size
    } else {
      h = trial;
    }
  }
  h_ = h;
  last_substeps_ = substeps;
  return true;
}

}  // namespace amsim::sim
