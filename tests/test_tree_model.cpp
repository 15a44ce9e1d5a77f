// The general rigid-body tree model: equal to the closed-form paper model, its defining
// properties on random trees, fixed-joint merging, validation, and no allocation in a step.
#include "sim/model.hpp"
#include "sim/rigid_body_tree.hpp"
#include "sim/tree_model.hpp"
#include "support/allocation_counter.hpp"
#include "support/model_checks.hpp"
#include "support/random.hpp"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <functional>
#include <optional>
#include <vector>

namespace amsim::sim {
namespace {

using test::Random;
using test::relativeError;

// The largest errors seen, printed once per test so the report can quote them.
struct MaxError {
  double value = 0.0;
  void note(double e) { value = std::max(value, e); }
};

// The general path (tree) against the closed form (both of Model's arm paths) on one vehicle.
void expectTreeEqualsClosedForm(const ModelParams& p, Random& rnd, int states, MaxError& worst) {
  const TreeModel tree(treeFromParams(p));
  ASSERT_EQ(tree.coordinates(), 8);
  for (const ArmPath path : {ArmPath::kAuto, ArmPath::kGeneral}) {
    const Model model(p, path);
    for (int trial = 0; trial < states; ++trial) {
      const Vec8 xi = rnd.positions(), xi_dot = rnd.velocities(), force = rnd.velocities(5.0);
      Dynamics d;
      model.evaluate(xi, xi_dot, d);
      TreeDynamics t;
      tree.evaluate(VecN(xi), VecN(xi_dot), t);
      const double eM = relativeError(t.M, d.M), eC = relativeError(t.C_xidot, d.C_xidot),
                   eG = relativeError(t.G, d.G);
      worst.note(std::max({eM, eC, eG}));
      EXPECT_LT(eM, 1e-12) << "trial " << trial;
      EXPECT_LT(eC, 1e-12) << "trial " << trial;
      EXPECT_LT(eG, 1e-12) << "trial " << trial;
      Vec8 acc;
      model.forwardDynamics(xi, xi_dot, force, acc);
      VecN acc_tree;
      tree.forwardDynamics(VecN(xi), VecN(xi_dot), VecN(force), acc_tree);
      // M may be ill-conditioned (1e-5 kg m^2 joints under a 2 kg body): compare residuals.
      const double eA = relativeError(d.M * acc_tree, force - d.C_xidot - d.G);
      worst.note(eA);
      EXPECT_LT(eA, 1e-12) << "trial " << trial;
    }
  }
}

TEST(TreeModel, EqualsTheClosedFormOnThePaperVehicle) {
  Random rnd(101);
  MaxError worst;
  expectTreeEqualsClosedForm(ModelParams{}, rnd, 200, worst);
  ModelParams l015;
  l015.links[0].length = l015.links[1].length = 0.15;
  expectTreeEqualsClosedForm(l015, rnd, 200, worst);
  std::printf("max relative difference, paper vehicle: %.3g\n", worst.value);
}

// Non-planar axes and mount offsets: everything ModelParams can express.
TEST(TreeModel, EqualsTheClosedFormOnRandomVehicles) {
  Random rnd(102);
  MaxError worst;
  for (int vehicle = 0; vehicle < 40; ++vehicle) {
    SCOPED_TRACE("vehicle " + std::to_string(vehicle));
    ModelParams p = rnd.modelParams();
    if (vehicle % 4 == 0) p.joint_axes = {Vec3(0, 1, 0), Vec3(0, -2, 0)};  // planar, with a sign
    expectTreeEqualsClosedForm(p, rnd, 25, worst);
  }
  std::printf("max relative difference, random vehicles: %.3g\n", worst.value);
}

// paramsFromTree inverts treeFromParams: exactly for the paper's vehicle, to rounding for
// any ModelParams (link 1's com_fraction is a quotient), and refuses other layouts.
TEST(TreeModel, ParamsFromTreeInvertsTreeFromParams) {
  const std::optional<ModelParams> paper = paramsFromTree(treeFromParams(ModelParams{}));
  ASSERT_TRUE(paper);
  const ModelParams d;
  EXPECT_EQ(paper->gravity, d.gravity);
  EXPECT_EQ(paper->base_mass, d.base_mass);
  EXPECT_EQ(paper->base_inertia, d.base_inertia);
  EXPECT_EQ(paper->mount_offset, d.mount_offset);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(paper->joint_axes[i], d.joint_axes[i]);
    EXPECT_EQ(paper->links[i].mass, d.links[i].mass);
    EXPECT_EQ(paper->links[i].length, d.links[i].length);
    EXPECT_EQ(paper->links[i].inertia, d.links[i].inertia);
    EXPECT_EQ(paper->links[i].com_fraction, d.links[i].com_fraction);
  }
  Random rnd(110);
  for (int vehicle = 0; vehicle < 40; ++vehicle) {
    ModelParams p = rnd.modelParams();
    for (Vec3& a : p.joint_axes) a.normalize();
    const RigidBodyTree tree = treeFromParams(p);
    const std::optional<ModelParams> q = paramsFromTree(tree);
    ASSERT_TRUE(q) << vehicle;
    const RigidBodyTree back = treeFromParams(*q);
    for (int b = 0; b < 3; ++b) {
      EXPECT_EQ(back.bodies[b].mass, tree.bodies[b].mass);
      EXPECT_EQ(back.bodies[b].origin_translation, tree.bodies[b].origin_translation);
      EXPECT_LT((back.bodies[b].axis - tree.bodies[b].axis).norm(), 1e-15);  // normalized twice
      EXPECT_EQ(back.bodies[b].inertia, tree.bodies[b].inertia);
      EXPECT_LT((back.bodies[b].com - tree.bodies[b].com).norm(), 1e-15 * (1.0 + tree.bodies[b].com.norm()));
    }
    const Model a(p), c(*q);
    const Vec8 xi = rnd.positions(), xi_dot = rnd.velocities();
    Dynamics da, dc;
    a.evaluate(xi, xi_dot, da);
    c.evaluate(xi, xi_dot, dc);
    EXPECT_LT(relativeError(dc.M, da.M), 1e-13);
    EXPECT_LT(relativeError(dc.C_xidot, da.C_xidot), 1e-13);
    EXPECT_LT(relativeError(dc.G, da.G), 1e-13);
  }
}

TEST(TreeModel, ParamsFromTreeRefusesOtherLayouts) {
  struct Case {
    std::function<void(RigidBodyTree&)> change;
    const char* reason;
  };
  const std::vector<Case> cases = {
      {[](RigidBodyTree& t) { t.bodies.pop_back(); }, "1 arm coordinate, not 2"},
      {[](RigidBodyTree& t) { t.bodies.push_back(t.bodies[2]), t.bodies[3].parent = 2, t.bodies[3].joint_name = "q3"; },
       "3 arm coordinates, not 2"},
      {[](RigidBodyTree& t) { t.bodies[2].parent = 0; }, "not one chain"},
      {[](RigidBodyTree& t) { t.bodies[1].joint = JointType::kPrismatic; }, "prismatic"},
      {[](RigidBodyTree& t) { t.bodies[0].com = Vec3(0.01, 0, 0); }, "base's centre of mass"},
      {[](RigidBodyTree& t) { t.bodies[2].inertia(0, 1) = t.bodies[2].inertia(1, 0) = 1e-7; }, "not diagonal"},
      {[](RigidBodyTree& t) { t.bodies[2].origin_rotation = Eigen::AngleAxisd(0.3, Vec3::UnitX()).toRotationMatrix(); },
       "rotated"},
      {[](RigidBodyTree& t) { t.bodies[2].origin_translation = Vec3(0.01, 0, -0.015); }, "joint 2"},
      {[](RigidBodyTree& t) { t.bodies[1].com = Vec3(0, 0.001, -0.0075); }, "centre of mass is not on"},
      {[](RigidBodyTree& t) { t.bodies[1].com = Vec3(0, 0, -0.02); }, "beyond joint 2"},
  };
  for (const Case& c : cases) {
    RigidBodyTree t = treeFromParams(ModelParams{});
    c.change(t);
    std::string why;
    EXPECT_FALSE(paramsFromTree(t, &why)) << c.reason;
    EXPECT_NE(why.find(c.reason), std::string::npos) << why;
  }
}

TEST(TreeModel, InertiaIsSymmetricPositiveDefiniteOnRandomTrees) {
  Random rnd(103);
  for (int trial = 0; trial < 100; ++trial) {
    const TreeModel model(rnd.tree(1 + trial % 2, 7));
    TreeDynamics d;
    const int N = model.coordinates();
    model.evaluate(rnd.positions(N), rnd.velocities(N, 2.0), d);
    EXPECT_LT((d.M - d.M.transpose()).norm(), 1e-14 * d.M.norm());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(d.M);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0) << "trial " << trial;
  }
}

// C xi_dot against the Christoffel symbols of finite differences of M, and M_dot - 2C skew.
TEST(TreeModel, CoriolisMatchesChristoffelSymbolsOnRandomTrees) {
  Random rnd(104);
  for (int trial = 0; trial < 12; ++trial) {
    const TreeModel model(rnd.tree(1 + trial % 2, 4));
    const int N = model.coordinates();
    const VecN xi = rnd.positions(N), xi_dot = rnd.velocities(N, 2.0);
    test::expectCoriolisMatchesChristoffel<TreeDynamics>(model, xi, xi_dot, trial);
  }
}

TEST(TreeModel, GravityIsTheGradientOfThePotentialOnRandomTrees) {
  Random rnd(105);
  for (int trial = 0; trial < 20; ++trial) {
    const TreeModel model(rnd.tree(1 + trial % 2, 7));
    const int N = model.coordinates();
    const VecN xi = rnd.positions(N);
    TreeDynamics d;
    model.evaluate(xi, VecN::Zero(N), d);
    EXPECT_LT(d.C_xidot.norm(), 1e-300);  // no velocity, no velocity-product force
    VecN grad(N);
    const double h = 1e-6;
    for (int k = 0; k < N; ++k) {
      VecN xp = xi, xm = xi;
      xp[k] += h;
      xm[k] -= h;
      grad[k] = (model.potentialEnergy(xp) - model.potentialEnergy(xm)) / (2 * h);
    }
    EXPECT_LT(relativeError(grad, d.G), 1e-7) << "trial " << trial;
  }
}

// Free motion without gravity: RK4 on the forward dynamics conserves kinetic energy.
TEST(TreeModel, FreeMotionWithoutGravityConservesKineticEnergy) {
  Random rnd(106);
  using State = std::vector<double>;
  for (int trial = 0; trial < 3; ++trial) {
    RigidBodyTree t = rnd.tree(2, 3);
    t.gravity = 0.0;
    const TreeModel model(t);
    const int N = model.coordinates();
    const VecN zero = VecN::Zero(N);
    auto system = [&](const State& x, State& dxdt, double) {
      const VecN xi = Eigen::Map<const Eigen::VectorXd>(x.data(), N);
      const VecN xi_dot = Eigen::Map<const Eigen::VectorXd>(x.data() + N, N);
      VecN acc;
      model.forwardDynamics(xi, xi_dot, zero, acc);
      for (int i = 0; i < N; ++i) {
        dxdt[i] = xi_dot[i];
        dxdt[N + i] = acc[i];
      }
    };
    State x(2 * N);
    const VecN xi0 = rnd.positions(N), v0 = rnd.velocities(N, 1.0);
    for (int i = 0; i < N; ++i) x[i] = xi0[i], x[N + i] = v0[i];
    auto energy = [&](const State& s) {
      return model.kineticEnergy(Eigen::Map<const Eigen::VectorXd>(s.data(), N),
                                 Eigen::Map<const Eigen::VectorXd>(s.data() + N, N));
    };
    const double e0 = energy(x);
    boost::numeric::odeint::runge_kutta4<State> rk4;
    for (int k = 0; k < 10000; ++k) rk4.do_step(system, x, k * 1e-4, 1e-4);
    EXPECT_NEAR(energy(x), e0, 1e-8 * e0) << "trial " << trial;
  }
}

TEST(TreeModel, ForwardDynamicsSolvesTheEquationsOfMotion) {
  Random rnd(107);
  for (int trial = 0; trial < 100; ++trial) {
    const TreeModel model(rnd.tree(1 + trial % 2, 7));
    const int N = model.coordinates();
    const VecN xi = rnd.positions(N), xi_dot = rnd.velocities(N, 2.0), force = rnd.velocities(N, 5.0);
    TreeDynamics d;
    model.evaluate(xi, xi_dot, d);
    VecN acc;
    model.forwardDynamics(xi, xi_dot, force, acc);
    EXPECT_LT(relativeError(d.M * acc, force - d.C_xidot - d.G), 1e-10) << "trial " << trial;
  }
}

// A body on a fixed joint is the same as the body on a revolute joint held at q = 0 with
// q_dot = 0: the merged tree's M, C xi_dot and G equal the unmerged tree's rows and
// columns of the other coordinates (an independent check of the composed inertias).
TEST(TreeModel, MergingFixedJointsEqualsAJointHeldStill) {
  Random rnd(108);
  for (int trial = 0; trial < 30; ++trial) {
    const RigidBodyTree fixed = rnd.tree(1 + trial % 2, 5, true, true);
    RigidBodyTree held = fixed;
    std::vector<int> keep = {0, 1, 2, 3, 4, 5};  // coordinates of `held` that `fixed` has
    int coordinate = 6;
    for (std::size_t i = 1; i < held.bodies.size(); ++i) {
      if (held.bodies[i].joint == JointType::kFixed) {
        held.bodies[i].joint = JointType::kRevolute;
        held.bodies[i].axis = rnd.unitVector();
      } else {
        keep.push_back(coordinate);
      }
      ++coordinate;
    }
    const TreeModel merged(fixed), full(held);
    ASSERT_EQ(merged.coordinates(), static_cast<int>(keep.size()));
    const int N = full.coordinates();
    VecN xi = rnd.positions(N), xi_dot = rnd.velocities(N, 2.0);
    VecN xi_m(keep.size()), xi_dot_m(keep.size());
    for (int c = 6; c < N; ++c)
      if (std::find(keep.begin(), keep.end(), c) == keep.end()) xi[c] = xi_dot[c] = 0.0;
    for (std::size_t k = 0; k < keep.size(); ++k) xi_m[k] = xi[keep[k]], xi_dot_m[k] = xi_dot[keep[k]];
    TreeDynamics a, b;
    merged.evaluate(xi_m, xi_dot_m, a);
    full.evaluate(xi, xi_dot, b);
    const int K = static_cast<int>(keep.size());
    Eigen::MatrixXd M(K, K);
    Eigen::VectorXd C(K), G(K);
    for (int i = 0; i < K; ++i) {
      C[i] = b.C_xidot[keep[i]];
      G[i] = b.G[keep[i]];
      for (int j = 0; j < K; ++j) M(i, j) = b.M(keep[i], keep[j]);
    }
    EXPECT_LT(relativeError(a.M, M), 1e-13) << "trial " << trial;
    EXPECT_LT(relativeError(a.C_xidot, C), 1e-12) << "trial " << trial;
    EXPECT_LT(relativeError(a.G, G), 1e-13) << "trial " << trial;
  }
}

TEST(TreeModel, MergeKeepsTheMergedLinksAsFrames) {
  RigidBodyTree t = treeFromParams(ModelParams{});
  TreeBody tool;
  tool.name = "tool";
  tool.parent = 2;
  tool.joint = JointType::kFixed;
  tool.origin_translation = Vec3(0, 0, -0.015);
  tool.mass = 0.01;
  t.bodies.push_back(tool);
  const RigidBodyTree m = mergeFixedJoints(t);
  ASSERT_EQ(m.bodies.size(), 3u);
  ASSERT_EQ(m.bodies[2].fixed_frames.size(), 1u);
  EXPECT_EQ(m.bodies[2].fixed_frames[0].name, "tool");
  EXPECT_EQ(m.bodies[2].fixed_frames[0].translation, Vec3(0, 0, -0.015));
  EXPECT_NEAR(m.bodies[2].mass, 0.06, 1e-15);
  // The centre of mass moves towards the tool: (0.05 * -0.0075 + 0.01 * -0.015) / 0.06.
  EXPECT_NEAR(m.bodies[2].com.z(), (0.05 * -0.0075 + 0.01 * -0.015) / 0.06, 1e-15);
}

TEST(TreeModel, NamesItsCoordinates) {
  const TreeModel model(treeFromParams(ModelParams{}));
  const std::vector<std::string> expected = {"x", "y", "z", "phi", "theta", "psi", "q1", "q2"};
  EXPECT_EQ(model.coordinateNames(), expected);
  EXPECT_NEAR(model.totalMass(), 2.099, 1e-15);
}

// Each rule of validateTree, by the field it names.
TEST(TreeModel, RejectsInvalidTrees) {
  auto expectPath = [](const RigidBodyTree& t, const std::string& path) {
    try {
      TreeModel m(t);
      ADD_FAILURE() << "accepted a tree with a bad " << path;
    } catch (const Error& e) {
      EXPECT_EQ(e.path(), path) << e.what();
      EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
    }
  };
  const RigidBodyTree good = treeFromParams(ModelParams{});
  RigidBodyTree t = good;
  t.bodies.clear();
  expectPath(t, "bodies");
  t = good;
  t.bodies[2].parent = 2;
  expectPath(t, "bodies.2.parent");
  t = good;
  t.bodies[1].axis = Vec3::Zero();
  expectPath(t, "bodies.1.axis");
  t = good;
  t.bodies[1].mass = -1.0;
  expectPath(t, "bodies.1.mass");
  t = good;
  t.bodies[0].mass = 0.0;
  expectPath(t, "bodies.0.mass");
  t = good;
  t.bodies[2].inertia(0, 1) = 1e-3;  // not symmetric
  expectPath(t, "bodies.2.inertia");
  t = good;
  t.bodies[2].inertia = -t.bodies[2].inertia;
  expectPath(t, "bodies.2.inertia");
  t = good;
  t.bodies[1].origin_rotation(0, 0) = 2.0;
  expectPath(t, "bodies.1.origin_rotation");
  t = good;
  t.bodies[2].com.x() = std::nan("");
  expectPath(t, "bodies.2.com");
  t = good;
  t.bodies[2].joint_name = "q1";
  expectPath(t, "bodies.2.joint_name");
  // A joint that moves nothing: M singular.
  t = good;
  t.bodies[2].mass = 0.0;
  t.bodies[2].inertia.setZero();
  expectPath(t, "bodies.2");
  // Too many joints.
  t = good;
  for (int i = 0; i < kMaxArmJoints; ++i) {
    TreeBody b = t.bodies.back();
    b.parent = static_cast<int>(t.bodies.size()) - 1;
    b.joint_name = "extra" + std::to_string(i);
    t.bodies.push_back(b);
  }
  expectPath(t, "bodies");
}

// evaluate and forwardDynamics on the largest tree allocate nothing.
TEST(TreeModel, AStepAllocatesNothing) {
  Random rnd(109);
  RigidBodyTree t = rnd.tree(2, 7, true, false);
  while (movingJointCount(t) < kMaxArmJoints) {  // two 7-joint arms: n = 14
    TreeBody b = rnd.body(static_cast<int>(t.bodies.size()) - 1, JointType::kRevolute,
                          "extra" + std::to_string(t.bodies.size()));
    t.bodies.push_back(b);
  }
  const TreeModel model(t);
  ASSERT_EQ(model.coordinates(), kMaxCoordinates);
  const int N = model.coordinates();
  std::array<VecN, 8> xi, xi_dot, force;
  for (int k = 0; k < 8; ++k) xi[k] = rnd.positions(N), xi_dot[k] = rnd.velocities(N, 2.0), force[k] = rnd.velocities(N, 5.0);
  TreeDynamics d;
  TreeTerms terms;
  VecN acc;
  double sum = 0.0;
  long allocations = 0;
  {
    test::AllocationCounter counter;
    for (int k = 0; k < 1000; ++k) {
      model.evaluate(xi[k % 8], xi_dot[k % 8], d);
      model.forwardDynamics(xi[k % 8], xi_dot[k % 8], force[k % 8], acc);
      model.computeTerms(xi[k % 8], xi_dot[k % 8], terms);
      model.dynamics(terms, d);
      model.forwardDynamics(terms, force[k % 8], acc);
      sum += d.M(7, 7) + acc[7];
    }
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_TRUE(std::isfinite(sum));
}

}  // namespace
}  // namespace amsim::sim
