#include "server/io/vehicle_description.hpp"

#include <fstream>
#include <sstream>

#include "sim/core/error.hpp"

#include <algorithm>
#include <map>
#include <utility>

namespace amsim::io {

namespace {

using nlohmann::json;

json vec3(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

// Row-major, so that rotation[3 * r + c] is R(r, c).
json mat3(const Mat3& m) {
  json out = json::array();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out.push_back(m(r, c));
  return out;
}

json pose(const Vec3& translation, const Mat3& rotation) {
  return {{"translation", vec3(translation)}, {"rotation", mat3(rotation)}};
}

const char* jointName(const sim::TreeBody& body, bool root) {
  if (root) return "free";
  return body.joint == sim::JointType::kPrismatic ? "prismatic" : "revolute";
}

// Where a link of the source tree is after merging: a body and the link's pose in it.
struct Placement {
  int body;
  Vec3 translation;
  Mat3 rotation;
};

const char* kindName(VehicleShape::Kind kind) {
  switch (kind) {
    case VehicleShape::Kind::kBox: return "box";
    case VehicleShape::Kind::kCylinder: return "cylinder";
    case VehicleShape::Kind::kSphere: return "sphere";
  }
  return "box";
}

}  // namespace

json vehicleDescription(const sim::RigidBodyTree& tree, const UrdfShapes& shapes) {
  const sim::RigidBodyTree merged = sim::mergeFixedJoints(tree);
  json coordinates = json::array();
  for (const char* name : {"x", "y", "z"}) coordinates.push_back({{"name", name}, {"unit", "m"}});
  for (const char* name : {"phi", "theta", "psi"}) coordinates.push_back({{"name", name}, {"unit", "rad"}});
  json bodies = json::array();
  json frames = json::array();
  std::map<std::string, Placement> placements;
  for (std::size_t k = 0; k < merged.bodies.size(); ++k) {
    const sim::TreeBody& b = merged.bodies[k];
    const bool root = k == 0;
    const int body = static_cast<int>(k);
    // Every moving body after the root is one arm coordinate, in body order (sim::TreeModel).
    const int coordinate = root ? -1 : 5 + body;
    if (!root)
      coordinates.push_back({{"name", b.joint_name}, {"unit", b.joint == sim::JointType::kPrismatic ? "m" : "rad"}});
    bodies.push_back({{"name", b.name},
                      {"parent", b.parent},
                      {"joint", jointName(b, root)},
                      {"coordinate", coordinate},
                      {"axis", root ? vec3(Vec3::Zero()) : vec3(b.axis)},
                      {"origin", root ? pose(Vec3::Zero(), Mat3::Identity())
                                      : pose(b.origin_translation, b.origin_rotation)}});
    placements.emplace(b.name, Placement{body, Vec3::Zero(), Mat3::Identity()});
    for (const sim::FixedFrame& f : b.fixed_frames) {
      frames.push_back({{"name", f.name}, {"body", body}, {"translation", vec3(f.translation)},
                        {"rotation", mat3(f.rotation)}});
      placements.emplace(f.name, Placement{body, f.translation, f.rotation});
    }
  }
  json drawn = json::array();
  for (std::size_t i = 0; i < shapes.shapes.size(); ++i) {
    const VehicleShape& s = shapes.shapes[i];
    const auto it = placements.find(s.link);
    if (it == placements.end())
      throw fieldError("shapes." + std::to_string(i) + ".link",
                       "shape " + std::to_string(i) + " is on link '" + s.link + "', which is not a link of the vehicle");
    const Placement& p = it->second;
    // The shape's pose in the merged body: the link's pose there composed with the shape's.
    json shape = {{"body", p.body}, {"link", s.link}, {"kind", kindName(s.kind)}};
    if (s.kind == VehicleShape::Kind::kBox) shape["size"] = vec3(s.size);
    else shape["radius"] = s.radius;
    if (s.kind == VehicleShape::Kind::kCylinder) shape["length"] = s.length;
    shape["translation"] = vec3(p.translation + p.rotation * s.translation);
    shape["rotation"] = mat3(p.rotation * s.rotation);
    if (s.has_color) shape["rgba"] = json::array({s.rgba[0], s.rgba[1], s.rgba[2], s.rgba[3]});
    drawn.push_back(std::move(shape));
  }
  json skipped = json::array();
  for (const SkippedShape& s : shapes.skipped) skipped.push_back({{"link", s.link}, {"reason", s.reason}});
  return {{"coordinates", std::move(coordinates)}, {"bodies", std::move(bodies)}, {"frames", std::move(frames)},
          {"shapes", std::move(drawn)}, {"skipped", std::move(skipped)}};
}

json vehicleDescription(const sim::ModelParams& params) {
  const sim::RigidBodyTree tree = sim::treeFromParams(params);
  UrdfShapes shapes;
  VehicleShape base;
  base.link = tree.bodies[0].name;
  base.kind = VehicleShape::Kind::kBox;
  base.size = Vec3(0.45, 0.45, 0.08);
  shapes.shapes.push_back(base);
  for (std::size_t i = 0; i < params.links.size(); ++i) {
    const double length = params.links[i].length;
    VehicleShape link;
    link.link = tree.bodies[i + 1].name;
    link.kind = VehicleShape::Kind::kCylinder;
    link.length = length;
    link.radius = std::max(0.004, length / 20.0);
    link.translation = Vec3(0.0, 0.0, -0.5 * length);
    shapes.shapes.push_back(link);
  }
  return vehicleDescription(tree, shapes);
}

json urdfVehicleDescription(const std::string& urdf_text, const std::string& source) {
  return vehicleDescription(treeFromUrdf(urdf_text, source), shapesFromUrdf(urdf_text, source));
}

json scenarioVehicleDescription(const sim::Scenario& scenario) {
  if (!scenario.urdf) return vehicleDescription(scenario.model);
  const sim::UrdfVehicle& urdf = *scenario.urdf;
  UrdfShapes shapes;
  if (!urdf.text.empty()) {
    shapes = shapesFromUrdf(urdf.text, "model.urdf_text");
  } else {
    std::ifstream in(urdf.path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    // The tree was loaded from this file; if it has since gone, the shapes are only drawing.
    if (in) shapes = shapesFromUrdf(text.str(), urdf.path);
  }
  return vehicleDescription(*urdf.tree, shapes);
}

}  // namespace amsim::io
