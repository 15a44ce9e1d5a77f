#include "server/io/foxglove_vehicle.hpp"

#include "server/io/foxglove_messages.hpp"
#include "server/io/urdf_model.hpp"
#include "server/io/vehicle_description.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace amsim::io::foxglove {

namespace {

constexpr std::array<double, 4> kBodyColor = {0.35, 0.38, 0.42, 1.0};
constexpr std::array<double, 4> kRotorColor = {0.1, 0.1, 0.1, 0.6};
constexpr std::array<double, 4> kArmColor = {0.95, 0.55, 0.1, 1.0};

SceneShape shape(int body, SceneShape::Kind kind, const Vec3& size, const Vec3& at, std::array<double, 4> rgba,
                 const Mat3& rotation = Mat3::Identity()) {
  return {body, kind, size, at, rotation, rgba};
}

// The paper vehicle's drawing: the model has no body geometry, so a typical quadrotor
// (rotors 0.25 m from the centre on the diagonals, a 0.25 m hub), and each link a cylinder
// hanging along -z of its frame from its joint, sized from the scenario's link lengths.
std::vector<SceneShape> paperDrawing(const sim::ModelParams& m) {
  const double arm = 0.25, rotor = 0.12, plate = 0.06, hub = 0.25;
  std::vector<SceneShape> out;
  out.push_back(shape(0, SceneShape::Kind::kCube, Vec3(hub, hub, plate), Vec3::Zero(), kBodyColor));
  for (int i = 0; i < 4; ++i) {
    const double a = M_PI / 4 + i * M_PI / 2;
    out.push_back(shape(0, SceneShape::Kind::kCylinder, Vec3(2 * rotor, 2 * rotor, 0.01),
                        Vec3(arm * std::cos(a), arm * std::sin(a), plate), kRotorColor));
  }
  for (int i = 0; i < 2; ++i) {
    const double length = m.links[i].length;
    const double diameter = std::max(0.01, 0.3 * length);
    out.push_back(shape(i + 1, SceneShape::Kind::kCylinder, Vec3(diameter, diameter, length), Vec3(0, 0, -length / 2),
                        kArmColor));
  }
  return out;
}

Vec3 vec3Of(const nlohmann::json& a) { return Vec3(a.at(0).get<double>(), a.at(1).get<double>(), a.at(2).get<double>()); }

Mat3 mat3Of(const nlohmann::json& a) {  // row-major (docs/api.md, "Vehicle description")
  Mat3 m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = a.at(3 * r + c).get<double>();
  return m;
}

std::string urdfText(const sim::UrdfVehicle& urdf) {
  if (!urdf.text.empty() || urdf.path.empty()) return urdf.text;
  // A scenario read with files (the CLI): the file it named. The server never has one.
  std::ifstream in(urdf.path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// The URDF's boxes, cylinders and spheres in the merged bodies' frames (the description
// composes a merged link's pose in); URDF's cylinder is along z about its centre, as
// Foxglove's is.
std::vector<SceneShape> urdfDrawing(const nlohmann::json& description) {
  std::vector<SceneShape> out;
  for (const auto& s : description.at("shapes")) {
    const int body = s.at("body").get<int>();
    const std::string kind = s.at("kind").get<std::string>();
    std::array<double, 4> rgba = body == 0 ? kBodyColor : kArmColor;
    if (s.contains("rgba")) for (int i = 0; i < 4; ++i) rgba[i] = s["rgba"].at(i).get<double>();
    const Vec3 at = vec3Of(s.at("translation"));
    const Mat3 rotation = mat3Of(s.at("rotation"));
    if (kind == "box") {
      out.push_back(shape(body, SceneShape::Kind::kCube, vec3Of(s.at("size")), at, rgba, rotation));
    } else if (kind == "cylinder") {
      const double d = 2 * s.at("radius").get<double>();
      out.push_back(shape(body, SceneShape::Kind::kCylinder, Vec3(d, d, s.at("length").get<double>()), at, rgba, rotation));
    } else if (kind == "sphere") {
      const double d = 2 * s.at("radius").get<double>();
      out.push_back(shape(body, SceneShape::Kind::kSphere, Vec3(d, d, d), at, rgba, rotation));
    }
  }
  return out;
}

}  // namespace

Vehicle::Vehicle(const sim::Scenario& scenario) : names_(sim::coordinateNames(scenario)) {
  if (scenario.closedForm()) {
    closed_.emplace(scenario.model);
    bodies_ = 3;
    frames_ = {{"base_link", -1, 0}, {"link1", 0, 1}, {"link2", 1, 2}};
    shapes_ = paperDrawing(scenario.model);
  } else {
    tree_.emplace(*scenario.urdf->tree);
    const sim::RigidBodyTree& tree = tree_->tree();
    bodies_ = static_cast<int>(tree.bodies.size());
    // Names a body's frame cannot take: the root's and the reference marker's, and one
    // already used (frame names are unique in /tf).
    std::set<std::string> used = {"base_link", "reference"};
    auto unique = [&](std::string name) {
      if (used.count(name)) name += "_link";
      while (used.count(name)) name += "_";
      used.insert(name);
      return name;
    };
    frames_.push_back({"base_link", -1, 0});
    for (int k = 1; k < bodies_; ++k) frames_.push_back({unique(tree.bodies[k].name), tree.bodies[k].parent, k});
    const std::string& root = tree.bodies[0].name;
    if (root != "base_link") frames_.push_back({unique(root), 0, 0, true});
    for (int k = 0; k < bodies_; ++k)
      for (const sim::FixedFrame& f : tree.bodies[k].fixed_frames)
        frames_.push_back({unique(f.name), k, k, true, f.translation, f.rotation});
    const std::string text = urdfText(*scenario.urdf);
    const std::string source = scenario.urdf->field();
    shapes_ = urdfDrawing(vehicleDescription(*scenario.urdf->tree, shapesFromUrdf(text, source)));
  }
  state_schema_ = stateSchemaText(names_);
  control_schema_ = controlSchemaText(names_);
}

void Vehicle::poses(const VecN& xi, BodyPoses& out) const {
  if (closed_) {
    const sim::VehiclePose p = closed_->pose(Vec8(xi.head<kDof>()));
    out.bodies = 3;
    out.position[0] = p.base;
    out.rotation[0] = p.R_IB;
    out.position[1] = p.joint1;
    out.rotation[1] = p.R_link1;
    out.position[2] = p.joint2;
    out.rotation[2] = p.R_link2;
    return;
  }
  sim::TreePoses t;
  tree_->poses(xi, t);
  out.bodies = t.bodies;
  for (int k = 0; k < t.bodies; ++k) {
    out.position[k] = t.position[k];
    out.rotation[k] = t.rotation[k];
  }
}

}  // namespace amsim::io::foxglove
