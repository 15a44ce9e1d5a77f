// A vehicle as clients draw and label it: its generalized coordinates with units, its
// bodies as a kinematic tree (enough to pose every body from xi), the links fixed joints
// merged into them, and primitive shapes in body frames. Served as `vehicle` in a
// session's and a scenario's JSON; the JSON shape is in docs/api.md, "Vehicle description".
#pragma once

#include "server/io/urdf_model.hpp"
#include "sim/model_params.hpp"
#include "sim/rigid_body_tree.hpp"
#include "sim/scenario.hpp"

#include <nlohmann/json.hpp>

#include <string>

namespace amsim::io {

// `tree` as loaded (fixed joints not yet merged: they are merged here, as sim::TreeModel
// does, so body and coordinate indices are the model's); `shapes` in the frames of the
// tree's links. Errors: the tree's (sim::validateTree), or a shape whose link is not in the
// tree (kInvalidInput, path "shapes.<i>.link").
nlohmann::json vehicleDescription(const sim::RigidBodyTree& tree, const UrdfShapes& shapes);

// The closed-form vehicle (sim::treeFromParams): a 0.45 x 0.45 x 0.08 m box for the base
// (the parameters give no frame size: the paper's 450 mm frame, as in models/paper.urdf)
// and each link a cylinder from its joint to the next joint (or its tip) along -z of its
// frame, of radius max(4 mm, length / 20). For ModelParams{} this is the description of
// models/paper.urdf.
nlohmann::json vehicleDescription(const sim::ModelParams& params);

// treeFromUrdf and shapesFromUrdf of the same text, described.
nlohmann::json urdfVehicleDescription(const std::string& urdf_text, const std::string& source);

// The scenario's vehicle: its URDF's tree with the shapes of its text (model.urdf_text) or
// file (model.urdf; unreadable now, the vehicle is described without shapes), or the
// closed-form vehicle of its parameters.
nlohmann::json scenarioVehicleDescription(const sim::Scenario& scenario);

}  // namespace amsim::io
