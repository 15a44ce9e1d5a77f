// The model against its defining properties and against MuJoCo.
#include "sim/model.hpp"
#include "sim/plant.hpp"
#include "support/model_checks.hpp"
#include "support/mujoco_oracle.hpp"
#include "support/random.hpp"

#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <cstring>

namespace amsim::sim {
namespace {

using test::MujocoOracle;
using test::relativeError;
using test::Random;

// The paper's links have Iz = 0, which MuJoCo rejects for a moving body: compare on the
// same geometry with a tiny Iz, plus random vehicles.
ModelParams paperLikeForMujoco() {
  ModelParams p;
  p.links[0].inertia.z() = 1e-7;
  p.links[1].inertia.z() = 1e-9;
  return p;
}

TEST(Model, InertiaIsSymmetricPositiveDefinite) {
  Random rnd(1);
  for (int trial = 0; trial < 200; ++trial) {
    const Model model(trial % 2 ? ModelParams{} : rnd.modelParams());
    Dynamics d;
    model.evaluate(rnd.positions(), rnd.velocities(), d);
    EXPECT_LT((d.M - d.M.transpose()).norm(), 1e-14 * d.M.norm());
    Eigen::SelfAdjointEigenSolver<Mat8> eig(d.M);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0) << "trial " << trial;
  }
}

// M, C xi_dot and G of `params` against MuJoCo's at `count` random states.
void expectAgreesWithMujoco(const ModelParams& params, Random& rnd, int count) {
  const Model model(params);
  MujocoOracle oracle(params);
  for (int trial = 0; trial < count; ++trial) {
    const Vec8 xi = rnd.positions(), xi_dot = rnd.velocities();
    Dynamics d;
    model.evaluate(xi, xi_dot, d);
    Mat8 M;
    Vec8 C, G;
    oracle.evaluate(xi, xi_dot, M, C, G);
    EXPECT_LT(relativeError(d.M, M), 1e-12) << "trial " << trial;
    EXPECT_LT(relativeError(d.C_xidot, C), 1e-10) << "trial " << trial;
    EXPECT_LT(relativeError(d.G, G), 1e-12) << "trial " << trial;
  }
}

TEST(Model, AgreesWithMujocoOnThePaperGeometry) {
  Random rnd(2);
  expectAgreesWithMujoco(paperLikeForMujoco(), rnd, 100);
}

TEST(Model, AgreesWithMujocoOnRandomVehicles) {
  Random rnd(3);
  for (int vehicle = 0; vehicle < 20; ++vehicle) {
    SCOPED_TRACE("vehicle " + std::to_string(vehicle));
    expectAgreesWithMujoco(rnd.modelParams(), rnd, 10);
  }
}

// Christoffel symbols from central differences of M: C_ij = sum_k 1/2 (dM_ij/dxi_k +
// dM_ik/dxi_j - dM_jk/dxi_i) xi_dot_k. Checks C xi_dot and the skew symmetry of M_dot - 2C.
TEST(Model, CoriolisMatchesChristoffelSymbolsAndMdotMinus2CIsSkew) {
  Random rnd(4);
  for (int trial = 0; trial < 20; ++trial) {
    const Model model(trial % 2 ? ModelParams{} : rnd.modelParams());
    const Vec8 xi = rnd.positions(), xi_dot = rnd.velocities();
    test::expectCoriolisMatchesChristoffel<Dynamics>(model, xi, xi_dot, trial);
  }
}

// G is the gradient of the potential energy computed from the bodies' heights.
TEST(Model, GravityIsTheGradientOfThePotential) {
  Random rnd(5);
  for (int trial = 0; trial < 20; ++trial) {
    const Model model(rnd.modelParams());
    const Vec8 xi = rnd.positions();
    Dynamics d;
    model.evaluate(xi, Vec8::Zero(), d);
    Vec8 grad;
    const double h = 1e-6;
    for (int k = 0; k < kDof; ++k) {
      Vec8 xp = xi, xm = xi;
      xp[k] += h;
      xm[k] -= h;
      grad[k] = (model.potentialEnergy(xp) - model.potentialEnergy(xm)) / (2 * h);
    }
    EXPECT_LT(relativeError(grad, d.G), 1e-7) << "trial " << trial;
  }
}

// Integrates the plant finely with RK4 and returns the energy drift and the work done.
struct EnergyRun {
  double initial_energy, final_energy, work;
};

EnergyRun integrateEnergy(const Model& model, const Vec8& u, Vec8 xi, Vec8 xi_dot, double T, int n) {
  Disturbance none;
  const VehicleModel vehicle(model);
  const VecN u_held = u;
  PlantSystem system{vehicle, none, u_held};
  PlantState x;
  Eigen::Map<Vec8>(x.data()) = xi;
  Eigen::Map<Vec8>(x.data() + kDof) = xi_dot;
  auto energy = [&](const PlantState& s) {
    return model.kineticEnergy(positions(s), velocities(s)) + model.potentialEnergy(positions(s));
  };
  boost::numeric::odeint::runge_kutta4<PlantState> rk4;
  EnergyRun r{energy(x), 0.0, 0.0};
  const double dt = T / n;
  double power_prev = velocities(x).dot(u);
  for (int k = 0; k < n; ++k) {
    rk4.do_step(std::cref(system), x, k * dt, dt);
    const double power = velocities(x).dot(u);
    r.work += 0.5 * (power_prev + power) * dt;  // trapezoid
    power_prev = power;
  }
  r.final_energy = energy(x);
  return r;
}

TEST(Model, FreeMotionWithoutGravityConservesKineticEnergy) {
  Random rnd(6);
  for (int trial = 0; trial < 4; ++trial) {
    ModelParams p = trial == 0 ? ModelParams{} : rnd.modelParams();
    p.gravity = 0.0;
    if (trial == 0) p.links[0].length = p.links[1].length = 0.15;  // a livelier arm
    const Model model(p);
    const EnergyRun r = integrateEnergy(model, Vec8::Zero(), rnd.positions(), rnd.velocities(1.0), 2.0, 20000);
    EXPECT_NEAR(r.final_energy, r.initial_energy, 1e-9 * r.initial_energy) << "trial " << trial;
  }
}

TEST(Model, EnergyChangesByTheWorkOfTheInputs) {
  Random rnd(7);
  for (int trial = 0; trial < 4; ++trial) {
    const Model model(rnd.modelParams());
    Vec8 u = rnd.velocities(0.5);
    const EnergyRun r = integrateEnergy(model, u, rnd.positions(), rnd.velocities(1.0), 1.0, 20000);
    const double change = r.final_energy - r.initial_energy;
    EXPECT_NEAR(change, r.work, 1e-6 * std::max(std::abs(r.work), 1.0)) << "trial " << trial;
  }
}

TEST(Model, TranslationalInertiaIsTheTotalMass) {
  const Model model;
  Dynamics d;
  Random rnd(8);
  model.evaluate(rnd.positions(), rnd.velocities(), d);
  EXPECT_NEAR(d.M(0, 0), 2.099, 1e-15);
  EXPECT_NEAR(d.G[2], 2.099 * 9.81, 1e-12);
}

// The structured solve in quasi-velocities against a plain 8x8 solve of M xi_ddot = F - C - G.
TEST(Model, ForwardDynamicsSolvesTheEquationsOfMotion) {
  Random rnd(9);
  for (int trial = 0; trial < 100; ++trial) {
    const Model model(trial % 2 ? ModelParams{} : rnd.modelParams());
    const Vec8 xi = rnd.positions(), xi_dot = rnd.velocities(), force = rnd.velocities(5.0);
    Dynamics d;
    model.evaluate(xi, xi_dot, d);
    const Vec8 expected = d.M.ldlt().solve(force - d.C_xidot - d.G);
    Vec8 xi_ddot;
    model.forwardDynamics(xi, xi_dot, force, xi_ddot);
    EXPECT_LT(relativeError(d.M * xi_ddot, force - d.C_xidot - d.G), 1e-10) << "trial " << trial;
    EXPECT_LT(relativeError(xi_ddot, expected), 1e-6) << "trial " << trial;  // M may be ill-conditioned
  }
}

// The planar arm's closed forms (both joint axes along +-y_B) against the general
// formulas on the same vehicle: M, C xi_dot, G and the forward dynamics at random states.
TEST(Model, PlanarArmPathMatchesTheGeneralPath) {
  Random rnd(10);
  for (int vehicle = 0; vehicle < 40; ++vehicle) {
    SCOPED_TRACE("vehicle " + std::to_string(vehicle));
    ModelParams p = vehicle == 0 ? ModelParams{} : rnd.modelParams();
    if (vehicle > 0) {
      // Either sign, any length (the model normalizes the axes).
      p.joint_axes[0] = Vec3(0.0, rnd.uniform(0.5, 2.0) * (vehicle % 2 ? 1.0 : -1.0), 0.0);
      p.joint_axes[1] = Vec3(0.0, rnd.uniform(0.5, 2.0) * (vehicle % 3 ? 1.0 : -1.0), 0.0);
    }
    const Model planar(p);
    const Model general(p, ArmPath::kGeneral);
    ASSERT_TRUE(planar.usesPlanarArm());
    ASSERT_FALSE(general.usesPlanarArm());
    for (int trial = 0; trial < 50; ++trial) {
      const Vec8 xi = rnd.positions(), xi_dot = rnd.velocities(), force = rnd.velocities(5.0);
      Dynamics a, b;
      planar.evaluate(xi, xi_dot, a);
      general.evaluate(xi, xi_dot, b);
      EXPECT_LT(relativeError(a.M, b.M), 1e-12) << "trial " << trial;
      EXPECT_LT(relativeError(a.C_xidot, b.C_xidot), 1e-12) << "trial " << trial;
      EXPECT_LT(relativeError(a.G, b.G), 1e-12) << "trial " << trial;
      Vec8 acc_a, acc_b;
      planar.forwardDynamics(xi, xi_dot, force, acc_a);
      general.forwardDynamics(xi, xi_dot, force, acc_b);
      EXPECT_LT(relativeError(acc_a, acc_b), 1e-12) << "trial " << trial;
    }
  }
}

TEST(Model, TakesThePlanarArmPathOnlyForAxesAlongY) {
  EXPECT_TRUE(Model().usesPlanarArm());
  ModelParams p;
  p.joint_axes[1] = Vec3(0.0, 1.0, 1e-3);
  EXPECT_FALSE(Model(p).usesPlanarArm());
  p.joint_axes = {Vec3::UnitX(), Vec3::UnitX()};  // parallel, but not along y_B
  EXPECT_FALSE(Model(p).usesPlanarArm());
  EXPECT_FALSE(Model(ModelParams{}, ArmPath::kGeneral).usesPlanarArm());
}

// The structured solve with M against a dense one, on both arm paths, and factored once
// against factored per call.
TEST(Model, SolveInertiaSolvesWithM) {
  Random rnd(11);
  for (int trial = 0; trial < 100; ++trial) {
    const Model model(trial % 2 ? ModelParams{} : rnd.modelParams());
    const Vec8 xi = rnd.positions(), xi_dot = rnd.velocities(), rhs = rnd.velocities(5.0);
    ModelTerms terms;
    model.computeTerms(xi, xi_dot, terms);
    Dynamics d;
    model.dynamics(terms, d);
    Vec8 x;
    model.solveInertia(terms, rhs, x);
    EXPECT_LT(relativeError(d.M * x, rhs), 1e-10) << "trial " << trial;
    // Factored once, solved twice: the same bits as the one-shot calls.
    InertiaFactor factor;
    model.factorInertia(terms, factor);
    Vec8 x_factored, acc, acc_factored;
    model.solveInertia(terms, factor, rhs, x_factored);
    model.forwardDynamics(terms, rhs, acc);
    model.forwardDynamics(terms, factor, rhs, acc_factored);
    EXPECT_EQ(0, std::memcmp(x.data(), x_factored.data(), sizeof(double) * 8)) << "trial " << trial;
    EXPECT_EQ(0, std::memcmp(acc.data(), acc_factored.data(), sizeof(double) * 8)) << "trial " << trial;
  }
}

TEST(Model, RejectsInvalidParameters) {
  ModelParams p;
  p.base_mass = -1;
  EXPECT_THROW({ Model m(p); }, Error);
  p = ModelParams{};
  p.links[1].length = std::nan("");
  try {
    Model m(p);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.path(), "links.1.length");
  }
  p = ModelParams{};
  p.joint_axes[0] = Vec3::Zero();
  EXPECT_THROW({ Model m(p); }, Error);
}

}  // namespace
}  // namespace amsim::sim
