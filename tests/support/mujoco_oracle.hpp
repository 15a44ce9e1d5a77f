// An independent evaluation of M, C xi_dot and G: the same vehicle built as a MuJoCo model
// (three slide joints, hinges about z, y, x for the Z-Y-X Euler angles, two arm hinges),
// so MuJoCo's own recursive algorithms compute the terms with no code shared with sim/.
#pragma once

#include "control/types.hpp"
#include "sim/model_params.hpp"
#include "sim/rigid_body_tree.hpp"
#include "sim/tree_model.hpp"

#include <array>

#include <memory>
#include <string>

struct mjModel_;
struct mjData_;

namespace amsim::test {

class MujocoOracle {
 public:
  explicit MujocoOracle(const sim::ModelParams& params);
  ~MujocoOracle();
  MujocoOracle(const MujocoOracle&) = delete;
  MujocoOracle& operator=(const MujocoOracle&) = delete;

  // The terms in amsim's coordinate order.
  void evaluate(const Vec8& xi, const Vec8& xi_dot, Mat8& M, Vec8& C_xidot, Vec8& G);

  static std::string xml(const sim::ModelParams& params);

 private:
  mjModel_* model_ = nullptr;
  mjData_* data_ = nullptr;
};

// The same for a rigid-body tree: an MJCF written from the (merged) tree with full
// precision, a body per tree body with its <inertial pos quat fullinertia mass>, hinge or
// slide joints with their axes, and the root's six joints slide x, y, z, hinge z, y, x (its
// first children) so that MuJoCo's coordinates are amsim's up to the order of the Euler
// angles. MuJoCo rejects a moving body whose mass or principal inertias are below 1e-15.
class TreeMujocoOracle {
 public:
  explicit TreeMujocoOracle(const sim::RigidBodyTree& tree);
  ~TreeMujocoOracle();
  TreeMujocoOracle(const TreeMujocoOracle&) = delete;
  TreeMujocoOracle& operator=(const TreeMujocoOracle&) = delete;

  int coordinates() const { return coordinates_; }
  // The terms in amsim's coordinate order (sized coordinates()).
  void evaluate(const VecN& xi, const VecN& xi_dot, MatN& M, VecN& C_xidot, VecN& G);
  // Puts the state into MuJoCo's qpos and qvel (for timing MuJoCo's own calls).
  void setState(const VecN& xi, const VecN& xi_dot);
  mjModel_* model() { return model_; }
  mjData_* data() { return data_; }

  static std::string xml(const sim::RigidBodyTree& merged_tree);

 private:
  mjModel_* model_ = nullptr;
  mjData_* data_ = nullptr;
  int coordinates_ = 0;
  std::array<int, sim::kMaxCoordinates> dof_{};  // MuJoCo's dof (and qpos) of coordinate i
};

}  // namespace amsim::test
