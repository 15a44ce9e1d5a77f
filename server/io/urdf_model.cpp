#include "server/io/urdf_model.hpp"

#include "sim/core/error.hpp"

#include <console_bridge/console.h>
#include <tinyxml2.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <utility>

namespace amsim::io {

namespace {

Error urdfError(const std::string& source, const std::string& message) {
  return fieldError("", source + ": " + message, "invalid_urdf");
}

std::string at(const tinyxml2::XMLElement* e) { return "line " + std::to_string(e->GetLineNum()) + ": "; }

std::string attr(const tinyxml2::XMLElement* e, const char* name) {
  const char* v = e ? e->Attribute(name) : nullptr;
  return v ? v : "";
}

// What the structure of the document says before urdfdom reads the values: the joints in
// file order, each checked for a supported type and for links that exist.
struct Outline {
  std::map<std::string, int> joint_order;  // joint name -> position in the file
};

Outline readOutline(const std::string& text, const std::string& source) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(text.c_str(), text.size()) != tinyxml2::XML_SUCCESS)
    throw urdfError(source, "not well-formed XML (line " + std::to_string(doc.ErrorLineNum()) +
                                "): " + (doc.ErrorStr() ? doc.ErrorStr() : "parse error"));
  const tinyxml2::XMLElement* robot = doc.RootElement();
  if (!robot || std::string(robot->Name()) != "robot")
    throw urdfError(source, "the root element is not <robot>");
  std::set<std::string> links;
  for (auto* l = robot->FirstChildElement("link"); l; l = l->NextSiblingElement("link")) {
    const std::string name = attr(l, "name");
    if (name.empty()) throw urdfError(source, at(l) + "<link> has no name");
    if (!links.insert(name).second) throw urdfError(source, at(l) + "<link name='" + name + "'> is defined twice");
  }
  if (links.empty()) throw urdfError(source, "<robot> has no <link>");
  Outline out;
  std::set<std::string> children;
  for (auto* j = robot->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    const std::string name = attr(j, "name");
    const std::string where = at(j) + "<joint name='" + name + "'>: ";
    if (name.empty()) throw urdfError(source, at(j) + "<joint> has no name");
    if (!out.joint_order.emplace(name, static_cast<int>(out.joint_order.size())).second)
      throw urdfError(source, where + "a second joint of that name");
    const std::string type = attr(j, "type");
    if (type == "planar" || type == "floating")
      throw urdfError(source, where + "type '" + type +
                                  "' is not supported (only the root floats; arm joints are revolute, "
                                  "continuous, prismatic or fixed)");
    if (type != "revolute" && type != "continuous" && type != "prismatic" && type != "fixed")
      throw urdfError(source, where + "unknown joint type '" + type + "'");
    if (j->FirstChildElement("mimic"))
      throw urdfError(source, where + "<mimic> is not supported (every moving joint is an independent coordinate)");
    for (const char* end : {"parent", "child"}) {
      const tinyxml2::XMLElement* e = j->FirstChildElement(end);
      const std::string link = attr(e, "link");
      if (link.empty()) throw urdfError(source, where + "no <" + std::string(end) + " link='...'/>");
      if (!links.count(link))
        throw urdfError(source, where + "its " + end + " '" + link + "' is not a link of the model (no <link name='" +
                                    link + "'>)");
    }
    const std::string child = attr(j->FirstChildElement("child"), "link");
    if (!children.insert(child).second)
      throw urdfError(source, where + "link '" + child + "' is already the child of another joint");
  }
  return out;
}

// Collects console_bridge's messages (urdfdom's diagnostics) instead of printing them.
class CapturingHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) errors.push_back(text);
  }
  std::vector<std::string> errors;
};

// console_bridge's handler is process-wide: one parse at a time.
std::mutex& parseMutex() {
  static std::mutex m;
  return m;
}

urdf::ModelInterfaceSharedPtr parseQuietly(const std::string& text, std::vector<std::string>& errors) {
  std::lock_guard<std::mutex> lock(parseMutex());
  CapturingHandler handler;
  const console_bridge::LogLevel level = console_bridge::getLogLevel();
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_ERROR);
  console_bridge::useOutputHandler(&handler);
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(text);
  } catch (...) {
    console_bridge::restorePreviousOutputHandler();
    console_bridge::setLogLevel(level);
    throw;
  }
  console_bridge::restorePreviousOutputHandler();
  console_bridge::setLogLevel(level);
  errors = std::move(handler.errors);
  return model;
}

std::string joined(const std::vector<std::string>& lines) {
  std::string out;
  for (const std::string& l : lines) out += (out.empty() ? "" : "; ") + l;
  return out;
}

Mat3 rotationOf(const urdf::Rotation& r) {
  return Eigen::Quaterniond(r.w, r.x, r.y, r.z).normalized().toRotationMatrix();
}

bool isIdentity(const urdf::Rotation& r) { return r.x == 0.0 && r.y == 0.0 && r.z == 0.0; }

Vec3 vec(const urdf::Vector3& v) { return Vec3(v.x, v.y, v.z); }

// The link's mass properties in its own frame; false when it has no <inertial>.
bool readInertial(const urdf::Link& link, sim::TreeBody& body, const std::string& source) {
  const urdf::InertialSharedPtr& in = link.inertial;
  if (!in) return false;
  if (!std::isfinite(in->mass) || in->mass < 0.0)
    throw urdfError(source, "<link name='" + link.name + "'>: <mass value='" + std::to_string(in->mass) +
                                "'> must be finite and not negative");
  body.mass = in->mass;
  body.com = vec(in->origin.position);
  Mat3 I;
  I << in->ixx, in->ixy, in->ixz, in->ixy, in->iyy, in->iyz, in->ixz, in->iyz, in->izz;
  if (!isIdentity(in->origin.rotation)) {
    const Mat3 R = rotationOf(in->origin.rotation);
    I = R * I * R.transpose();
    I = 0.5 * (I + I.transpose());
  }
  body.inertia = I;
  return true;
}

struct Builder {
  const std::string& source;
  const Outline& outline;
  sim::RigidBodyTree tree;
  std::vector<bool> has_inertial;

  void add(const urdf::Link& link, const urdf::Joint* joint, int parent) {
    sim::TreeBody b;
    b.name = link.name;
    b.parent = parent;
    if (joint) {
      const std::string where = "<joint name='" + joint->name + "'>: ";
      b.joint_name = joint->name;
      b.origin_translation = vec(joint->parent_to_joint_origin_transform.position);
      b.origin_rotation = rotationOf(joint->parent_to_joint_origin_transform.rotation);
      switch (joint->type) {
        case urdf::Joint::REVOLUTE:
        case urdf::Joint::CONTINUOUS: b.joint = sim::JointType::kRevolute; break;
        case urdf::Joint::PRISMATIC: b.joint = sim::JointType::kPrismatic; break;
        case urdf::Joint::FIXED: b.joint = sim::JointType::kFixed; break;
        default: throw urdfError(source, where + "unsupported joint type");
      }
      if (joint->mimic) throw urdfError(source, where + "<mimic> is not supported");
      if (b.joint != sim::JointType::kFixed) {
        const Vec3 axis = vec(joint->axis);
        if (!axis.allFinite() || !(axis.norm() > 1e-12))
          throw urdfError(source, where + "<axis xyz> must be a non-zero vector");
        b.axis = axis.normalized();
      }
    }
    has_inertial.push_back(readInertial(link, b, source));
    const int index = static_cast<int>(tree.bodies.size());
    tree.bodies.push_back(std::move(b));
    // Children in the order their joints appear in the file.
    std::vector<std::pair<int, std::size_t>> order;
    for (std::size_t c = 0; c < link.child_joints.size(); ++c)
      order.emplace_back(outline.joint_order.at(link.child_joints[c]->name), c);
    std::sort(order.begin(), order.end());
    for (const auto& [pos, c] : order) add(*link.child_links[c], link.child_joints[c].get(), index);
  }
};

// Each moving body (or the root) with the links fixed to it must have mass: an <inertial>
// somewhere and a positive total.
void checkMovingBodies(const Builder& b, const std::string& source) {
  const auto& bodies = b.tree.bodies;
  const int count = static_cast<int>(bodies.size());
  std::vector<int> host(count);
  std::vector<double> mass(count, 0.0);
  std::vector<bool> inertial(count, false);
  for (int i = 0; i < count; ++i) {
    host[i] = (i > 0 && bodies[i].joint == sim::JointType::kFixed) ? host[bodies[i].parent] : i;
    mass[host[i]] += bodies[i].mass;
    inertial[host[i]] = inertial[host[i]] || b.has_inertial[i];
  }
  for (int i = 0; i < count; ++i) {
    if (host[i] != i) continue;
    const std::string what = i == 0 ? "the root link '" + bodies[i].name + "' (the multirotor's body)"
                                    : "link '" + bodies[i].name + "' (moved by joint '" + bodies[i].joint_name + "')";
    if (!inertial[i]) throw urdfError(source, "<link name='" + bodies[i].name + "'>: " + what + " has no <inertial>");
    if (!(mass[i] > 0.0))
      throw urdfError(source, "<link name='" + bodies[i].name + "'>: " + what + " has zero mass");
  }
}

}  // namespace

sim::RigidBodyTree treeFromUrdf(const std::string& text, const std::string& source) {
  const Outline outline = readOutline(text, source);
  std::vector<std::string> errors;
  const urdf::ModelInterfaceSharedPtr model = parseQuietly(text, errors);
  if (!model) throw urdfError(source, "urdfdom rejected the model: " + (errors.empty() ? "no reason given" : joined(errors)));
  if (!errors.empty()) throw urdfError(source, "malformed element: " + joined(errors));
  const urdf::LinkConstSharedPtr root = model->getRoot();
  if (!root) throw urdfError(source, "no root link");
  Builder b{source, outline, {}, {}};
  b.add(*root, nullptr, -1);
  if (b.tree.bodies.size() != model->links_.size())
    throw urdfError(source, "some links are not connected to the root link '" + root->name + "'");
  checkMovingBodies(b, source);
  const int moving = sim::movingJointCount(b.tree);
  if (moving > sim::kMaxArmJoints)
    throw urdfError(source, std::to_string(moving) + " moving joints; at most " + std::to_string(sim::kMaxArmJoints) +
                                " are supported");
  try {
    sim::validateTree(b.tree);
  } catch (const Error& e) {
    throw urdfError(source, e.what());
  }
  return std::move(b.tree);
}

namespace {

// What the document says about shapes before urdfdom reads it: the links in file order,
// and the <visual>/<collision> elements of a geometry urdfdom does not know (it would drop
// them with an error line, which a vehicle's file must not have), taken out of the text
// urdfdom gets and listed as skipped.
struct ShapeOutline {
  std::string text;  // the document without those elements
  std::vector<std::string> links;
  std::map<std::string, std::vector<SkippedShape>> unknown_visuals, unknown_collisions;
};

bool drawableOrMesh(const std::string& geometry) {
  return geometry == "box" || geometry == "cylinder" || geometry == "sphere" || geometry == "mesh";
}

ShapeOutline readShapeOutline(const std::string& text, const std::string& source) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(text.c_str(), text.size()) != tinyxml2::XML_SUCCESS)
    throw urdfError(source, "not well-formed XML (line " + std::to_string(doc.ErrorLineNum()) +
                                "): " + (doc.ErrorStr() ? doc.ErrorStr() : "parse error"));
  tinyxml2::XMLElement* robot = doc.RootElement();
  if (!robot || std::string(robot->Name()) != "robot") throw urdfError(source, "the root element is not <robot>");
  ShapeOutline out;
  for (auto* l = robot->FirstChildElement("link"); l; l = l->NextSiblingElement("link")) {
    const std::string name = attr(l, "name");
    out.links.push_back(name);
    for (const char* kind : {"visual", "collision"}) {
      auto& unknown = std::string(kind) == "visual" ? out.unknown_visuals : out.unknown_collisions;
      for (auto* e = l->FirstChildElement(kind); e;) {
        auto* next = e->NextSiblingElement(kind);
        const tinyxml2::XMLElement* g = e->FirstChildElement("geometry");
        const tinyxml2::XMLElement* shape = g ? g->FirstChildElement() : nullptr;
        if (shape && !drawableOrMesh(shape->Name())) {
          // Appended piecewise: GCC 12 warns falsely (-Wrestrict) on the one-expression form.
          std::string reason = "<";
          reason.append(kind).append(">: '").append(shape->Name()).append("' shapes are not drawn (not a URDF geometry)");
          unknown[name].push_back({name, std::move(reason)});
          l->DeleteChild(e);
        }
        e = next;
      }
    }
  }
  tinyxml2::XMLPrinter printer;
  doc.Print(&printer);
  out.text = printer.CStr();
  return out;
}

std::string number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void requirePositive(double v, const std::string& what, const std::string& where, const std::string& source) {
  if (!std::isfinite(v) || !(v > 0.0))
    throw urdfError(source, where + what + "='" + number(v) + "'> must be finite and positive");
}

// One element's geometry as a shape; false (and a skipped entry) for a mesh.
bool readShape(const std::string& link, const char* element, const urdf::Geometry& geometry, const urdf::Pose& origin,
               const std::string& source, VehicleShape& shape, std::vector<SkippedShape>& skipped) {
  const std::string where = "<link name='" + link + "'>: <" + element + "> <";
  shape.link = link;
  shape.translation = vec(origin.position);
  shape.rotation = rotationOf(origin.rotation);
  switch (geometry.type) {
    case urdf::Geometry::BOX: {
      const auto& box = static_cast<const urdf::Box&>(geometry);
      shape.kind = VehicleShape::Kind::kBox;
      shape.size = vec(box.dim);
      for (int i = 0; i < 3; ++i) requirePositive(shape.size[i], "box size", where, source);
      return true;
    }
    case urdf::Geometry::CYLINDER: {
      const auto& cylinder = static_cast<const urdf::Cylinder&>(geometry);
      shape.kind = VehicleShape::Kind::kCylinder;
      shape.radius = cylinder.radius;
      shape.length = cylinder.length;
      requirePositive(shape.radius, "cylinder radius", where, source);
      requirePositive(shape.length, "cylinder length", where, source);
      return true;
    }
    case urdf::Geometry::SPHERE: {
      shape.kind = VehicleShape::Kind::kSphere;
      shape.radius = static_cast<const urdf::Sphere&>(geometry).radius;
      requirePositive(shape.radius, "sphere radius", where, source);
      return true;
    }
    case urdf::Geometry::MESH: {
      const std::string& file = static_cast<const urdf::Mesh&>(geometry).filename;
      skipped.push_back({link, "<" + std::string(element) + ">: mesh shapes are not drawn (" + file + ")"});
      return false;
    }
  }
  skipped.push_back({link, "<" + std::string(element) + ">: unknown geometry"});
  return false;
}

// urdfdom has already put the robot-level material of the element's name in `material`.
// A material that only names a texture keeps urdfdom's default colour: not a colour given.
void readColor(const urdf::MaterialSharedPtr& material, VehicleShape& shape) {
  if (!material) return;
  const urdf::Color& c = material->color;
  const bool default_color = c.r == 0.0f && c.g == 0.0f && c.b == 0.0f && c.a == 1.0f;
  if (!material->texture_filename.empty() && default_color) return;
  // (urdfdom itself rejects components outside [0, 1].)
  shape.rgba = {c.r, c.g, c.b, c.a};
  shape.has_color = true;
}

}  // namespace

UrdfShapes shapesFromUrdf(const std::string& text, const std::string& source) {
  const ShapeOutline outline = readShapeOutline(text, source);
  std::vector<std::string> errors;
  const urdf::ModelInterfaceSharedPtr model = parseQuietly(outline.text, errors);
  if (!model) throw urdfError(source, "urdfdom rejected the model: " + (errors.empty() ? "no reason given" : joined(errors)));
  if (!errors.empty()) throw urdfError(source, "malformed element: " + joined(errors));
  UrdfShapes out;
  auto unknown = [](const std::map<std::string, std::vector<SkippedShape>>& m, const std::string& link) {
    const auto it = m.find(link);
    return it == m.end() ? std::vector<SkippedShape>{} : it->second;
  };
  for (const std::string& name : outline.links) {
    const urdf::LinkConstSharedPtr link = model->getLink(name);
    if (!link) continue;
    std::vector<SkippedShape> skipped = unknown(outline.unknown_visuals, name);
    std::size_t drawn = 0;
    for (const urdf::VisualSharedPtr& v : link->visual_array) {
      if (!v || !v->geometry) continue;
      VehicleShape shape;
      if (!readShape(name, "visual", *v->geometry, v->origin, source, shape, skipped)) continue;
      readColor(v->material, shape);
      out.shapes.push_back(std::move(shape));
      ++drawn;
    }
    // A link drawn by no visual (none, or only meshes) is drawn by its collision shapes.
    if (drawn == 0) {
      const std::vector<SkippedShape> collisions = unknown(outline.unknown_collisions, name);
      skipped.insert(skipped.end(), collisions.begin(), collisions.end());
      for (const urdf::CollisionSharedPtr& c : link->collision_array) {
        if (!c || !c->geometry) continue;
        VehicleShape shape;
        if (readShape(name, "collision", *c->geometry, c->origin, source, shape, skipped))
          out.shapes.push_back(std::move(shape));
      }
    }
    out.skipped.insert(out.skipped.end(), skipped.begin(), skipped.end());
  }
  return out;
}

sim::RigidBodyTree loadUrdfFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw fieldError("", path + ": cannot read the URDF file", "invalid_urdf");
  std::ostringstream text;
  text << in.rdbuf();
  return treeFromUrdf(text.str(), path);
}

}  // namespace amsim::io
