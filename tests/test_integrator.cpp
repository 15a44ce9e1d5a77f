// The plant integrators: fixed-step RK4 converges at 4th order, Dormand-Prince meets its
// tolerances. Both on the real plant (the paper's vehicle with 0.15 m links, moving
// under gravity, a constant input and a sinusoidal disturbance).
#include "sim/integrator.hpp"
#include "sim/model.hpp"
#include "sim/plant.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace amsim::sim {
namespace {

struct PlantCase {
  Model model;
  Disturbance disturbance = paperDisturbance();
  VecN u;
  PlantState x0;
};

// Far from the Euler-angle singularity for the whole run (theta stays well below pi/2),
// with the arm swinging: its small inertia makes it the fastest part of the motion.
PlantCase lively() {
  ModelParams p;
  p.links[0].length = p.links[1].length = 0.15;
  const Model model(p);
  Vec8 u = Vec8(0.01, -0.02, 0.9 * model.totalMass() * p.gravity, 0.003, -0.002, 0.001, 0.0, 0.0);
  const Vec8 xi(0.1, -0.2, 1.0, 0.1, -0.05, 0.3, 0.4, -0.6);
  const Vec8 xi_dot(0.5, -0.3, 0.2, 0.2, -0.1, 0.3, 2.0, -3.0);
  PlantState x0;
  Eigen::Map<Vec8>(x0.data()) = xi;
  Eigen::Map<Vec8>(x0.data() + kDof) = xi_dot;
  // The paper's sinusoid, scaled to each coordinate's inertia (1 N m would spin the arm
  // up to hundreds of rad/s within the second).
  Disturbance disturbance = paperDisturbance();
  disturbance.terms[0].amplitude = Vec8(0.5, 0.5, 0.5, 0.1, 0.1, 0.1, 1e-3, 1e-4);
  return PlantCase{model, disturbance, u, x0};
}

// Integrates from 0 to T in intervals of dt, as the simulation does.
PlantState integrate(const PlantCase& c, const IntegratorSettings& settings, double T, double dt,
                     int* total_substeps = nullptr) {
  PlantIntegrator integrator(settings);
  const VehicleModel vehicle(c.model);
  const PlantSystem system{vehicle, c.disturbance, c.u};
  PlantState x = c.x0, dxdt;
  const int n = static_cast<int>(std::lround(T / dt));
  int substeps = 0;
  for (int k = 0; k < n; ++k) {
    const double t = k * dt;
    system(x, dxdt, t);
    EXPECT_TRUE(integrator.advance(system, x, dxdt, t, dt)) << "interval " << k;
    substeps += integrator.lastSubsteps();
  }
  if (total_substeps) *total_substeps = substeps;
  return x;
}

// NaN-propagating, so a run that blew up cannot pass as "no error".
double maxAbsDiff(const PlantState& a, const PlantState& b) {
  double m = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double d = std::abs(a[i] - b[i]);
    if (!(d <= m)) m = d;
  }
  return m;
}

double maxAbs(const PlantState& a) {
  double m = 0.0;
  for (double v : a) m = std::max(m, std::abs(v));
  return m;
}

TEST(Integrator, Rk4ConvergesAtFourthOrder) {
  const PlantCase c = lively();
  const IntegratorSettings rk4;
  const double T = 1.0;
  const PlantState reference = integrate(c, rk4, T, 1.0 / 12800);
  ASSERT_LT(std::abs(positions(reference)[4]), 1.0) << "the run went near gimbal lock";
  double previous_error = 0.0;
  for (double dt : {1.0 / 100, 1.0 / 200, 1.0 / 400, 1.0 / 800}) {
    const double error = maxAbsDiff(integrate(c, rk4, T, dt), reference);
    ASSERT_GT(error, 1e-11) << "dt " << dt << ": error at the rounding level, the test says nothing";
    if (previous_error > 0.0) {
      const double order = std::log2(previous_error / error);
      EXPECT_GT(order, 3.8) << "dt " << dt << " error " << error << " previous " << previous_error;
      EXPECT_LT(order, 4.2) << "dt " << dt << " error " << error << " previous " << previous_error;
    }
    previous_error = error;
  }
}

TEST(Integrator, Rk4TakesOneStepPerInterval) {
  const PlantCase c = lively();
  int substeps = 0;
  integrate(c, IntegratorSettings{}, 0.1, 0.01, &substeps);
  EXPECT_EQ(substeps, 10);
}

// Local error control does not bound the global error by the tolerance exactly; over
// this 1 s run it stays within a small multiple of it, and tightens with it.
TEST(Integrator, Dopri5MeetsItsTolerance) {
  const PlantCase c = lively();
  const double T = 1.0;
  const PlantState reference = integrate(c, IntegratorSettings{}, T, 1.0 / 6400);
  const double scale = maxAbs(reference);
  double previous_error = 0.0;
  int previous_substeps = 0;
  for (double tol : {1e-5, 1e-7, 1e-9}) {
    IntegratorSettings settings;
    settings.type = IntegratorType::kDopri5;
    settings.rtol = tol;
    settings.atol = tol;
    int substeps = 0;
    // Large intervals, so the step is the integrator's choice.
    const double error = maxAbsDiff(integrate(c, settings, T, 0.1, &substeps), reference);
    EXPECT_LT(error, 20 * tol * scale) << "tolerance " << tol << " substeps " << substeps;
    if (previous_error > 0.0) {
      EXPECT_LT(error, previous_error) << "tolerance " << tol;
      EXPECT_GT(substeps, previous_substeps) << "tolerance " << tol;
    }
    previous_error = error;
    previous_substeps = substeps;
  }
  EXPECT_GT(previous_substeps, 10) << "the adaptive integrator never subdivided an interval";
}

// Ends exactly on each interval's end, whatever step it carries over.
TEST(Integrator, Dopri5LandsOnTheIntervalEnd) {
  const PlantCase c = lively();
  IntegratorSettings settings;
  settings.type = IntegratorType::kDopri5;
  const double dt = 1e-3;
  const PlantState fine = integrate(c, settings, 0.05, dt);
  const PlantState coarse = integrate(c, settings, 0.05, 0.05);
  EXPECT_LT(maxAbsDiff(fine, coarse), 1e-6 * maxAbs(fine));
}

TEST(Integrator, Dopri5ReportsWhenItCannotMeetTheTolerance) {
  const PlantCase c = lively();
  IntegratorSettings settings;
  settings.type = IntegratorType::kDopri5;
  settings.rtol = settings.atol = 1e-12;
  settings.max_substeps = 3;
  PlantIntegrator integrator(settings);
  const VehicleModel vehicle(c.model);
  const PlantSystem system{vehicle, c.disturbance, c.u};
  PlantState x = c.x0, dxdt;
  system(x, dxdt, 0.0);
  EXPECT_FALSE(integrator.advance(system, x, dxdt, 0.0, 1.0));
  EXPECT_GT(integrator.lastSubsteps(), settings.max_substeps);
}

}  // namespace
}  // namespace amsim::sim
