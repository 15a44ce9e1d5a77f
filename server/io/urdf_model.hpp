// A URDF file as sim's rigid-body tree (sim::RigidBodyTree), parsed by liburdfdom.
//
// Mapping (docs/model.md, "URDF"): the root link is the multirotor's body (free-floating;
// the six base coordinates are added by the model); every revolute, continuous or prismatic
// joint is one arm coordinate, in depth-first order from the root with the children of a
// link taken in the order their joints appear in the file, named by the joint's name;
// fixed joints stay in the tree as JointType::kFixed (sim::TreeModel merges them). Joint
// origins and axes as URDF defines them (axes normalized); each link's inertia is turned
// into the link frame by its <inertial><origin rpy> (R I R'), its centre of mass is the
// inertial origin's xyz. Visual and collision elements, limits, dynamics, transmissions
// and gazebo tags are ignored.
//
// Errors are amsim::Error (kInvalidInput, code "invalid_urdf") whose message starts with
// the source's name and names the element: a malformed file, a joint whose parent or child
// is not a link of the model, an unknown, planar or floating joint type, a <mimic> joint,
// a zero axis, a negative mass, a moving body (or the root) without <inertial> or with zero
// mass, more than sim::kMaxArmJoints moving joints. urdfdom's own messages (it logs to
// stderr through console_bridge) are captured, never printed, and reported in the error.
#pragma once

#include "sim/rigid_body_tree.hpp"

#include <array>
#include <string>
#include <vector>

namespace amsim::io {

// `source` names the text in error messages (a path, or "model.urdf_text").
sim::RigidBodyTree treeFromUrdf(const std::string& urdf_text, const std::string& source);

// Reads and parses the file at `path` (an Error naming it when it cannot be read).
sim::RigidBodyTree loadUrdfFile(const std::string& path);

// A primitive shape to draw a link with, from its <visual> elements (or, for a link that
// has none, its <collision> elements), in the order they appear.
struct VehicleShape {
  enum class Kind { kBox, kCylinder, kSphere };
  std::string link;  // the link whose frame the pose is in
  Kind kind = Kind::kBox;
  Vec3 size = Vec3::Zero();  // box: edge lengths along the shape's x, y, z, m
  double radius = 0.0;       // cylinder and sphere, m
  double length = 0.0;       // cylinder: along the shape's z axis (URDF's convention), m
  // The shape's frame in its link's frame: the element's <origin xyz rpy>.
  Vec3 translation = Vec3::Zero();
  Mat3 rotation = Mat3::Identity();
  // The element's <material>: its own <color rgba> or the robot-level material of that
  // name. has_color is false without one, or for a material that only names a texture.
  std::array<double, 4> rgba = {0.0, 0.0, 0.0, 1.0};
  bool has_color = false;
};

// A visual or collision element that is not drawn, and why.
struct SkippedShape {
  std::string link;
  std::string reason;  // "mesh shapes are not drawn (package://arm/meshes/base.stl)"
};

struct UrdfShapes {
  std::vector<VehicleShape> shapes;  // links in file order, each link's elements in order
  std::vector<SkippedShape> skipped;
};

// The drawable shapes of every link: boxes, cylinders and spheres; meshes and geometry
// types urdfdom does not know (a <capsule>) are listed in `skipped`. Errors as for
// treeFromUrdf (invalid_urdf, starting with `source`): a malformed file or element, a
// size, radius or length that is not finite and positive, a <color rgba> outside [0, 1].
UrdfShapes shapesFromUrdf(const std::string& urdf_text, const std::string& source);

}  // namespace amsim::io
