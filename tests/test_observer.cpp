// The disturbance observer: with the exact nominal model, f_hat approaches a constant
// disturbance as exp(-w_obs t), where w_obs is the bandwidth the gain Y was chosen for.
#include "control/observer.hpp"
#include "sim/model.hpp"
#include "sim/simulation.hpp"
#include "support/random.hpp"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <cmath>
#include <limits>
#include <string>

namespace amsim::control {
namespace {

// What a reset estimate may differ from zero by: p = -Y (M xi_dot) and the estimate's
// Y (M xi_dot) + p cancel exactly when both products round alike, but a build that fuses
// multiply-adds (x86-64-v3, scripts/local-march) rounds them differently, by an ulp.
constexpr double kResetResidue = 1e-12;

// Decay rate of |err| between two times, from the log of its ratio.
double decayRate(double err_early, double err_late, double t_early, double t_late) {
  return std::log(err_early / err_late) / (t_late - t_early);
}

// A rigid system M xi_ddot + C xi_dot + G = u + f with constant M, C xi_dot and G
// (diagonal M, so Y = w diag(M) gives L = Y M^-1 = w I), moved by a varying input.
// The plant's velocity is advanced exactly over each sample, as the observer assumes.
TEST(Observer, ConvergesToAConstantDisturbanceAtTheBandwidthRate) {
  test::Random rnd(1);
  NominalDynamics nominal;
  nominal.M = Vec8(2.1, 2.1, 2.1, 1.24, 1.24, 2.48, 1.1e-3, 1.5e-5).asDiagonal();
  nominal.C_xidot = rnd.velocities(0.5);
  nominal.G = Vec8(0, 0, 20.6, 0, 0, 0, 1e-3, 1e-4);
  const Vec8 f = Vec8(1.0, -0.5, 0.3, 0.8, -1.0, 0.2, 0.05, -0.01);
  const double dt = 1e-4;

  for (double w_obs : {5.0, 20.0, 80.0}) {
    DisturbanceObserver observer(DisturbanceObserver::gainForBandwidth(nominal.M, w_obs));
    Vec8 xi_dot = rnd.velocities(0.1);
    observer.reset(xi_dot);
    EXPECT_LT(observer.estimate(xi_dot).cwiseAbs().maxCoeff(), kResetResidue);

    const double t_early = 0.5 / w_obs, t_late = 4.0 / w_obs;
    Vec8 err_early = Vec8::Zero();
    const int steps = static_cast<int>(std::lround(t_late / dt));
    for (int k = 1; k <= steps; ++k) {
      const Vec8 u = Vec8::Constant(std::sin(3.0 * k * dt));
      observer.update(xi_dot, nominal, u, dt);
      const Vec8 xi_ddot = nominal.M.llt().solve(u + f - nominal.C_xidot - nominal.G);
      xi_dot += dt * xi_ddot;
      if (k == static_cast<int>(std::lround(t_early / dt))) err_early = f - observer.estimate(xi_dot);
    }
    const Vec8 err_late = f - observer.estimate(xi_dot);
    for (int i = 0; i < kDof; ++i) {
      // The error keeps its sign (a first-order lag, no overshoot) and decays at w_obs.
      EXPECT_GT(err_early[i] * f[i], 0.0) << "w_obs " << w_obs << " coordinate " << i;
      EXPECT_GT(err_late[i] * f[i], 0.0);
      EXPECT_NEAR(decayRate(std::abs(err_early[i]), std::abs(err_late[i]), t_early, t_late), w_obs,
                  0.01 * w_obs)
          << "w_obs " << w_obs << " coordinate " << i;
    }
    EXPECT_LT((f - observer.estimate(xi_dot)).cwiseAbs().maxCoeff(), 0.02 * f.cwiseAbs().maxCoeff());
  }
}

// The same in the closed loop of a Simulation: exact nominal model (scales 1), a constant
// disturbance, holding the start state. The vehicle's inertia is not diagonal (the arm
// couples to the base and its two links to each other), so the error decays as
// exp(-Y M0^-1 t), whose rates spread around w_obs.
TEST(Observer, ConvergesInTheClosedLoopAtTheBandwidthRate) {
  sim::Scenario scenario;
  scenario.nominal = {1.0, 1.0, 1.0};
  scenario.duration = 0.3;
  scenario.dt = 1e-4;
  for (int i = 0; i < kDof; ++i) scenario.reference.terms[i] = sim::ReferenceTerm::constant(0.0);
  const Vec8 f = Vec8(1.0, -0.5, 0.3, 0.2, -0.2, 0.1, 0.01, -0.002);
  scenario.disturbance.count = 1;
  scenario.disturbance.terms[0].kind = sim::DisturbanceTerm::Kind::kConstant;
  scenario.disturbance.terms[0].amplitude = f;
  const double w_obs = 20.0;
  scenario.controller.observer.bandwidth = w_obs;

  sim::Simulation sim(scenario);
  EXPECT_EQ(sim.sample().f_hat, Vec8::Zero());
  const double t_early = 0.025, t_late = 0.2;
  Vec8 err_early = Vec8::Zero();
  while (sim.time() < t_late - 0.5 * scenario.dt) {
    ASSERT_TRUE(sim.advance()) << sim.divergenceReason();
    if (sim.steps() == static_cast<std::uint64_t>(std::lround(t_early / scenario.dt)))
      err_early = f - sim.sample().f_hat;
  }
  const Vec8 err_late = f - sim.sample().f_hat;

  // With M0 exact, f_hat_dot = L (f - f_hat), L = Y M0^-1, frozen at the start state:
  // err(t) = exp(-L t) err(0). L is similar to the symmetric S = Y^1/2 M0^-1 Y^1/2.
  sim::VehicleDynamics d;
  sim.model().evaluate(scenario.xi0, scenario.xi_dot0, d);
  const Vec8 sqrt_Y = sim.observer().gain().cwiseSqrt();
  const Mat8 M = d.M;
  const Mat8 S = sqrt_Y.asDiagonal() * M.llt().solve(Mat8(sqrt_Y.asDiagonal()));
  const Eigen::SelfAdjointEigenSolver<Mat8> eig(S);
  // Y = w diag(M0) puts every eigenvalue of L near w (the arm's coupling spreads them).
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.8 * w_obs);
  EXPECT_LT(eig.eigenvalues().maxCoeff(), 1.25 * w_obs);
  const Vec8 decay = (-(t_late - t_early) * eig.eigenvalues().array()).exp().matrix();
  const Mat8 propagator = sqrt_Y.asDiagonal() * eig.eigenvectors() * decay.asDiagonal() *
                          eig.eigenvectors().transpose() * sqrt_Y.cwiseInverse().asDiagonal();
  const Vec8 predicted = propagator * err_early;
  for (int i = 0; i < kDof; ++i) {
    const double observed_rate = decayRate(std::abs(err_early[i]), std::abs(err_late[i]), t_early, t_late);
    const double predicted_rate = decayRate(std::abs(err_early[i]), std::abs(predicted[i]), t_early, t_late);
    EXPECT_NEAR(observed_rate, predicted_rate, 0.02 * predicted_rate) << "coordinate " << kCoordinateNames[i];
    EXPECT_NEAR(observed_rate, w_obs, 0.25 * w_obs) << "coordinate " << kCoordinateNames[i];
  }
}

TEST(Observer, ResetStartsFromAZeroEstimate) {
  test::Random rnd(2);
  const Vec8 Y = Vec8::LinSpaced(0.5, 4.0);
  DisturbanceObserver observer(Y);
  EXPECT_EQ(observer.gain(), Y);
  NominalDynamics nominal;
  Vec8 xi_dot = rnd.velocities();
  observer.reset(xi_dot);
  for (int k = 0; k < 50; ++k) observer.update(xi_dot, nominal, rnd.velocities(), 0.01);
  ASSERT_GT(observer.estimate(xi_dot).norm(), 0.0);
  xi_dot = rnd.velocities();
  observer.reset(xi_dot);
  EXPECT_LT(observer.estimate(xi_dot).cwiseAbs().maxCoeff(), kResetResidue);
}

TEST(Observer, RejectsAnInvalidGain) {
  const double bad_values[] = {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(),
                               std::numeric_limits<double>::infinity()};
  for (double bad : bad_values) {
    Vec8 Y = Vec8::Ones();
    Y[6] = bad;
    try {
      DisturbanceObserver observer(Y);
      ADD_FAILURE() << "Y = " << bad << " accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("q1"), std::string::npos) << e.what();
      EXPECT_EQ(e.path(), "Y");
      EXPECT_EQ(e.code(), "out_of_range");
    }
    EXPECT_THROW(DisturbanceObserver::gainForBandwidth(Mat8::Identity(), bad), Error);
  }
  EXPECT_EQ(DisturbanceObserver::gainForBandwidth(2.0 * Mat8::Identity(), 3.0), Vec8::Constant(6.0));
}

}  // namespace
}  // namespace amsim::control
