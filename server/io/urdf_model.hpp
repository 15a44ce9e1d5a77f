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

#include <string>

namespace amsim::io {

// `source` names the text in error messages (a path, or "model.urdf_text").
sim::RigidBodyTree treeFromUrdf(const std::string& urdf_text, const std::string& source);

// Reads and parses the file at `path` (an Error naming it when it cannot be read).
sim::RigidBodyTree loadUrdfFile(const std::string& path);

}  // namespace amsim::io
