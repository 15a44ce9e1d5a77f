// Advances the plant over one sample interval with the control held: a fixed RK4 step, or
// Dormand-Prince 5(4) with error control taking as many sub-steps as the tolerances need.
// Both come from Boost.Odeint on a fixed-size state, so nothing allocates.
#pragma once

#include "sim/plant.hpp"
#include "sim/scenario.hpp"

#include <boost/numeric/odeint/stepper/controlled_runge_kutta.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta_dopri5.hpp>

namespace amsim::sim {

class PlantIntegrator {
 public:
  explicit PlantIntegrator(const IntegratorSettings& settings);

  // x(t) -> x(t + dt). dxdt0 is the derivative at (x, t). Returns false when the adaptive
  // integrator needed more than max_substeps or its step collapsed (a stiff or
  // diverging plant); x is then left where it stopped.
  bool advance(const PlantSystem& system, PlantState& x, const PlantState& dxdt0, double t,
               double dt);

  // Sub-steps the last advance() took (1 for RK4).
  int lastSubsteps() const { return last_substeps_; }

 private:
  using Rk4 = boost::numeric::odeint::runge_kutta4<PlantState>;
  using Dopri5 = boost::numeric::odeint::controlled_runge_kutta<
      boost::numeric::odeint::runge_kutta_dopri5<PlantState>>;

  IntegratorSettings settings_;
  Rk4 rk4_;
  Dopri5 dopri5_;
  double h_ = 0.0;  // the adaptive step carried from one interval to the next
  int last_substeps_ = 0;
};

}  // namespace amsim::sim
