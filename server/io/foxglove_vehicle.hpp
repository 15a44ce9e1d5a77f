// The vehicle as the Foxglove channels show it, built once per session from its scenario:
// the coordinate names (the fields of the state and control messages, and so their
// schemas), its frames in /tf and the shapes its scene draws on them.
//
// Frames (each "<session id>/<name>" on the wire): the root body is "base_link" (the
// layout follows it, whatever the vehicle); every other body of the merged tree is its
// link's name; a link a fixed joint merged into a body is a frame of its own, fixed in
// that body; a URDF root link not named base_link gets a frame of its name at base_link,
// so that every URDF link has a frame (Foxglove's URDF layer, with the frame prefix
// "<id>/", poses a model by them).
//   - the paper's closed-form vehicle: base_link, link1, link2, posed by sim::Model::pose,
//     drawn as docs/foxglove.md says (a box and four rotor discs, the links as cylinders);
//   - a URDF vehicle: posed by sim::TreeModel::poses, drawn with the URDF's boxes,
//     cylinders and spheres (io::vehicleDescription's shapes); meshes are not drawn.
#pragma once

#include "sim/core/types.hpp"
#include "sim/model.hpp"
#include "sim/scenario.hpp"
#include "sim/tree_model.hpp"

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace amsim::io::foxglove {

struct VehicleFrame {
  std::string name;  // without the session's prefix
  int parent = -1;   // index into frames(); -1: "world" (the root only)
  int body = 0;      // the tree body it moves with
  // A frame fixed in its body (a merged link, the root's alias): its pose in the body's
  // frame. A body's own frame is posed from xi.
  bool fixed = false;
  Vec3 translation = Vec3::Zero();
  Mat3 rotation = Mat3::Identity();
};

// A primitive of the scene, in its body's frame (so on that body's frame entity).
struct SceneShape {
  enum class Kind { kCube, kCylinder, kSphere };
  int body = 0;
  Kind kind = Kind::kCube;
  Vec3 size = Vec3::Zero();  // foxglove's: a cylinder's is (diameter, diameter, length)
  Vec3 translation = Vec3::Zero();
  Mat3 rotation = Mat3::Identity();
  std::array<double, 4> rgba{};
};

// Every body's world pose at one state, in tree order.
struct BodyPoses {
  int bodies = 0;
  std::array<Vec3, sim::kMaxBodies> position;
  std::array<Mat3, sim::kMaxBodies> rotation;
};

class Vehicle {
 public:
  // Throws amsim::Error when a URDF vehicle's tree or shapes cannot be read (as the
  // scenario reader would).
  explicit Vehicle(const sim::Scenario& scenario);

  const std::vector<std::string>& coordinateNames() const { return names_; }
  // Bodies first (the root at 0, in tree order: frame k is body k), then fixed frames.
  const std::vector<VehicleFrame>& frames() const { return frames_; }
  int bodies() const { return bodies_; }
  const std::vector<SceneShape>& shapes() const { return shapes_; }
  bool closedForm() const { return closed_.has_value(); }
  void poses(const VecN& xi, BodyPoses& out) const;
  // The State and Control schemas keyed by this vehicle's names (the paper vehicle's are
  // schemaText(topic)'s); the other topics' schemas are shared.
  const std::string& stateSchema() const { return state_schema_; }
  const std::string& controlSchema() const { return control_schema_; }

 private:
  std::vector<std::string> names_;
  std::optional<sim::Model> closed_;
  std::optional<sim::TreeModel> tree_;
  int bodies_ = 0;
  std::vector<VehicleFrame> frames_;
  std::vector<SceneShape> shapes_;
  std::string state_schema_, control_schema_;
};

}  // namespace amsim::io::foxglove
