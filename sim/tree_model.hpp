// The dynamics of a rigid-body tree on a free-floating base, in the 6 + n coordinates
//   xi = [x, y, z, phi, theta, psi, q_1 .. q_n]
// (x, y, z: the root body's frame origin in the inertial frame; Z-Y-X Euler angles,
// R_IB = Rz(psi) Ry(theta) Rx(phi); the arm's joint coordinates in body order):
//   M(xi) xi_ddot + C(xi, xi_dot) xi_dot + G(xi) = u + f.
// M by the composite rigid body algorithm, C xi_dot by recursive Newton-Euler, both over
// the tree in body-frame spatial quantities (the base's velocity nu = (v_B, w_B, q_dot) =
// J xi_dot, J = blkdiag(R_IB', Q, I_n)), then mapped to xi: M = J' Mt J, C xi_dot = J' b,
// G = -J' g_nu. Everything a step touches has a fixed capacity (kMaxCoordinates): no
// allocation after construction. Immutable once built; share it by const reference.
// See docs/model.md, "The rigid-body tree".
#pragma once

#include "sim/core/types.hpp"
#include "sim/rigid_body_tree.hpp"

#include <array>
#include <string>
#include <vector>

namespace amsim::sim {


struct TreeDynamics {
  MatN M;
  VecN C_xidot;
  VecN G;
};

// The model at one state in the quasi-velocities nu (see above): Mt's blocks, the
// velocity-product forces b (from Newton-Euler with the base's bias acceleration J_dot
// xi_dot) and the generalized gravity force g_nu. One computation serves M, C xi_dot, G
// and the forward dynamics.
struct TreeTerms {
  int n = 0;  // arm coordinates
  Mat3 R, Q;
  double sf, cf, st, ct;
  double mass;        // the whole tree's: Mt_vv = mass I
  Vec3 first_moment;  // sum of m_i c_i about the root's origin, root axes: Mt_vw = -skew(it)
  Mat3 Mt_ww;         // the tree's rotational inertia about the root's origin
  std::array<Vec3, kMaxArmJoints> Mt_vq, Mt_wq;  // columns per arm coordinate
  Eigen::Matrix<double, kMaxArmJoints, kMaxArmJoints> Mt_qq;  // top-left n x n used
  Vec3 b_v, b_w;
  std::array<double, kMaxArmJoints> b_q;
  Vec3 g_v, g_w;
  std::array<double, kMaxArmJoints> g_q;
};

// Every body's frame in the inertial frame at one state (bodies in tree order).
struct TreePoses {
  int bodies = 0;
  std::array<Vec3, kMaxBodies> position;
  std::array<Mat3, kMaxBodies> rotation;
};

class TreeModel {
 public:
  // Merges fixed joints (mergeFixedJoints; so validates) and checks that every arm
  // coordinate moves some mass (M positive definite at xi = 0): Error (kInvalidInput)
  // naming the body otherwise.
  explicit TreeModel(const RigidBodyTree& tree);

  // The tree after merging: bodies[0] the root, bodies[k] (k >= 1) on arm coordinate k.
  const RigidBodyTree& tree() const { return tree_; }
  int armCoordinates() const { return n_; }
  int coordinates() const { return 6 + n_; }
  double totalMass() const { return total_mass_; }
  // "x", "y", "z", "phi", "theta", "psi", then the joints' names.
  std::vector<std::string> coordinateNames() const;

  // M(xi), C(xi, xi_dot) xi_dot and G(xi); xi and xi_dot of size coordinates(). Sizes
  // `out` to coordinates(). No allocation.
  void evaluate(const VecN& xi, const VecN& xi_dot, TreeDynamics& out) const;
  // xi_ddot = M^-1 (force - C xi_dot - G), solved in nu (Mt's translational block is
  // mass I, so a Cholesky factorization of its (3 + n) x (3 + n) Schur complement), without
  // forming M. NaN when M is singular (theta = +-pi/2). No allocation.
  void forwardDynamics(const VecN& xi, const VecN& xi_dot, const VecN& force, VecN& xi_ddot) const;

  void computeTerms(const VecN& xi, const VecN& xi_dot, TreeTerms& terms) const;
  void dynamics(const TreeTerms& terms, TreeDynamics& out) const;
  void forwardDynamics(const TreeTerms& terms, const VecN& force, VecN& xi_ddot) const;
  // x = M^-1 rhs at the state of `terms`, by the same solve (NaN when M is singular).
  void solveInertia(const TreeTerms& terms, const VecN& rhs, VecN& x) const;

  void poses(const VecN& xi, TreePoses& out) const;
  double kineticEnergy(const VecN& xi, const VecN& xi_dot) const;
  double potentialEnergy(const VecN& xi) const;

 private:
  // Per body, in the order of tree_.bodies (body 0, the root, has no joint).
  struct Body {
    int parent;
    bool prismatic;
    bool origin_is_identity;  // origin_rotation == I: saves a 3x3 product per step
    Vec3 axis;
    Vec3 origin_translation;
    Mat3 origin_rotation;
    double mass;
    Vec3 first_moment;  // mass * com
    Mat3 inertia_origin;  // about the body frame's origin, body axes
  };

  // M^-1 (F - C xi_dot - G) with the bias, M^-1 F without.
  void solve(const TreeTerms& terms, const VecN& force, bool with_bias, VecN& out) const;

  RigidBodyTree tree_;
  int n_ = 0;
  double total_mass_ = 0.0;
  std::array<Body, kMaxBodies> bodies_{};
};

}  // namespace amsim::sim
