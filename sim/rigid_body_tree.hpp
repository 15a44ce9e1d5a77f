// A general rigid-body tree: the multirotor's body as a free-floating root plus n arm
// bodies, each hanging from a parent by a revolute or prismatic joint (or a fixed one,
// merged away before the dynamics see it). Plain values, Eigen only, no I/O: a URDF loader
// (server/io/urdf_model) or the paper's parameters (treeFromParams) produce one, and
// sim::TreeModel computes its dynamics. See docs/model.md, "The rigid-body tree".
#pragma once

#include "sim/core/types.hpp"
#include "sim/model_params.hpp"

#include <optional>
#include <string>
#include <vector>

namespace amsim::sim {

// The capacities (sim/core/types.hpp), also by their sim:: names.
using ::amsim::kMaxArmJoints;
using ::amsim::kMaxCoordinates;
// Bodies one tree may have: the root and one per arm coordinate.
inline constexpr int kMaxBodies = 1 + kMaxArmJoints;

enum class JointType { kRevolute, kPrismatic, kFixed };

// A frame that a fixed joint merged into a body: a link of the source model that moves
// rigidly with `TreeBody` (its pose in that body's frame), kept for drawing and naming.
struct FixedFrame {
  std::string name;
  Vec3 translation = Vec3::Zero();
  Mat3 rotation = Mat3::Identity();
};

struct TreeBody {
  std::string name;        // the link's name
  std::string joint_name;  // the joint to the parent ("" for the root)
  int parent = -1;         // index into RigidBodyTree::bodies; -1 only for the root
  JointType joint = JointType::kRevolute;
  // The joint's unit axis in the joint frame (which is this body's frame: a revolute joint
  // turns about it, a prismatic one slides along it). Unused for the root and fixed joints.
  Vec3 axis = Vec3::UnitZ();
  // The joint frame in the parent's frame at q = 0: body frame = parent frame moved by
  // (origin_translation, origin_rotation), then by the joint's motion about/along axis.
  Vec3 origin_translation = Vec3::Zero();
  Mat3 origin_rotation = Mat3::Identity();
  double mass = 0.0;                 // kg
  Vec3 com = Vec3::Zero();           // centre of mass in the body frame, m
  Mat3 inertia = Mat3::Zero();       // about the centre of mass, body-frame axes, kg m^2
  std::vector<FixedFrame> fixed_frames;  // links merged into this body (mergeFixedJoints)
};

// bodies[0] is the root (the multirotor base, free-floating: its frame origin is the base
// position x, y, z and its axes are turned by R_IB = Rz(psi) Ry(theta) Rx(phi)); every
// other body's parent comes before it. Each moving joint is one arm coordinate, in body
// order: xi = [x, y, z, phi, theta, psi, q_1 .. q_n].
struct RigidBodyTree {
  double gravity = 9.81;  // m/s^2 along -z of the inertial frame
  std::vector<TreeBody> bodies;
};

// Throws an Error (kInvalidInput, "out_of_range") naming the field ("bodies.2.inertia")
// and the body when the tree is not one the dynamics can take: no root, a parent that does
// not come first, non-finite values, a zero axis, an origin rotation that is not a
// rotation, a negative mass, an inertia that is not symmetric positive semi-definite, a
// root without positive mass and positive definite inertia, or more than kMaxArmJoints
// moving joints. Fixed joints are allowed here (mergeFixedJoints removes them).
void validateTree(const RigidBodyTree& tree);

// The same tree with every body on a fixed joint merged into its parent: masses add, the
// centre of mass is the mass-weighted mean, inertias are rotated into the parent's axes
// and moved to the new centre of mass (parallel axes); the merged body's children hang
// from the parent with their origins composed. Axes are normalized. Body order (and so
// the coordinate order) is kept. Validates first (validateTree).
RigidBodyTree mergeFixedJoints(const RigidBodyTree& tree);

// The number of moving joints (arm coordinates) of a tree.
int movingJointCount(const RigidBodyTree& tree);

// The closed-form model's vehicle (sim::Model) as a tree: the base, then link 1 on joint
// q1 at mount_offset with axis joint_axes[0], then link 2 on q2 at (0, 0, -length_1) in
// link 1's frame with axis joint_axes[1]; each link's centre of mass at
// (0, 0, -com_fraction * length) and inertia diag(links[i].inertia). Names: "base",
// "link1", "link2"; joints "q1", "q2". Does not validate (Model's rules differ).
RigidBodyTree treeFromParams(const ModelParams& params);

// The inverse, where there is one: the closed-form model's parameters of a tree (fixed
// joints merged first) that is that vehicle's layout: two revolute joints in one chain
// from the root, the root's centre of mass at its frame origin, every inertia diagonal in
// its body's axes, no origin rotation, joint 2 at (0, 0, -length_1) in link 1's frame and
// each link's centre of mass at (0, 0, -d), d >= 0 (and within link 1 for link 1). Link 2's
// length, which only places its tip, is twice its centre of mass's distance (com_fraction
// 0.5). treeFromParams of the result is the tree (to the bit for the paper's numbers,
// models/paper.urdf; link 1's com_fraction is a quotient, so to rounding otherwise).
// nullopt otherwise, with the first difference in `why` when given ("3 arm coordinates,
// not 2", "a joint origin is rotated", ...). Validates (mergeFixedJoints).
std::optional<ModelParams> paramsFromTree(const RigidBodyTree& tree, std::string* why = nullptr);

}  // namespace amsim::sim
