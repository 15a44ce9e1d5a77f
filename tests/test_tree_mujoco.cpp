// The general tree model against MuJoCo 2.2.2 (an MJCF written from the same tree with full
// precision; MuJoCo's own composite-inertia and Newton-Euler code): M, C xi_dot and G at
// random states for every shipped model and for random trees, to 1e-9 relative.
#include "server/io/urdf_model.hpp"
#include "sim/tree_model.hpp"
#include "support/model_checks.hpp"
#include "support/mujoco_oracle.hpp"
#include "support/random.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

namespace amsim::sim {
namespace {

using test::Random;
using test::TreeMujocoOracle;
using test::relativeError;

struct Worst {
  double M = 0, C = 0, G = 0;
};

// M, C xi_dot and G of `tree` against MuJoCo's at `states` random states.
void expectAgreesWithMujoco(const RigidBodyTree& tree, Random& rnd, int states, Worst& worst) {
  const TreeModel model(tree);
  TreeMujocoOracle oracle(tree);
  ASSERT_EQ(oracle.coordinates(), model.coordinates());
  const int N = model.coordinates();
  for (int trial = 0; trial < states; ++trial) {
    const VecN xi = rnd.positions(N), xi_dot = rnd.velocities(N, 2.0);
    TreeDynamics d;
    model.evaluate(xi, xi_dot, d);
    MatN M;
    VecN C, G;
    oracle.evaluate(xi, xi_dot, M, C, G);
    const double eM = relativeError(d.M, M), eC = relativeError(d.C_xidot, C), eG = relativeError(d.G, G);
    worst.M = std::max(worst.M, eM);
    worst.C = std::max(worst.C, eC);
    worst.G = std::max(worst.G, eG);
    EXPECT_LT(eM, 1e-9) << "trial " << trial;
    EXPECT_LT(eC, 1e-9) << "trial " << trial;
    EXPECT_LT(eG, 1e-9) << "trial " << trial;
  }
}

std::string modelPath(const std::string& name) { return std::string(AMSIM_MODELS_DIR) + "/" + name; }

TEST(TreeMujoco, ShippedModelsAgreeWithMujoco) {
  Random rnd(301);
  for (const char* file : {"paper.urdf", "arm3_pyp.urdf", "dual_arm.urdf", "arm7.urdf", "dual_arm7.urdf"}) {
    SCOPED_TRACE(file);
    RigidBodyTree tree = io::loadUrdfFile(modelPath(file));
    if (std::string(file) == "paper.urdf") {
      // MuJoCo rejects the paper's links (Iz = 0) as moving bodies: a tiny axial inertia, on
      // both sides of the comparison.
      tree.bodies[1].inertia(2, 2) = 1e-7;
      tree.bodies[2].inertia(2, 2) = 1e-9;
    }
    Worst worst;
    expectAgreesWithMujoco(tree, rnd, 50, worst);
    std::printf("%-15s max relative error M %.2g, C xi_dot %.2g, G %.2g\n", file, worst.M, worst.C, worst.G);
  }
}

// Random axes, origins (translations and rotations), centres of mass, full inertias; 1 to
// 7 joints per arm (some prismatic, some links on fixed joints), one or two arms.
TEST(TreeMujoco, RandomTreesAgreeWithMujoco) {
  Random rnd(302);
  Worst worst;
  for (int trial = 0; trial < 40; ++trial) {
    SCOPED_TRACE("tree " + std::to_string(trial));
    expectAgreesWithMujoco(rnd.tree(1 + trial % 2, 7), rnd, 10, worst);
  }
  std::printf("random trees    max relative error M %.2g, C xi_dot %.2g, G %.2g\n", worst.M, worst.C, worst.G);
}

}  // namespace
}  // namespace amsim::sim
