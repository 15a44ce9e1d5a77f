#include "server/io/foxglove_messages.hpp"

#include "control/anftsmc.hpp"
#include "control/nftsmc.hpp"
#include "control/smc.hpp"
#include "server/io/json_text.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace amsim::io::foxglove {

// Ordered, so coordinates read x, y, z, phi, ... in Foxglove's message and schema views.
using json = nlohmann::ordered_json;

namespace {

std::string toText(const json& value) { return value.dump(-1, ' ', false, json::error_handler_t::replace); }

// --- schemas --------------------------------------------------------------------------

json number() { return {{"type", "number"}}; }
json integer() { return {{"type", "integer"}}; }
json string() { return {{"type", "string"}}; }
json boolean() { return {{"type", "boolean"}}; }
json object(json properties, const char* description = nullptr) {
  json o = {{"type", "object"}, {"properties", std::move(properties)}};
  if (description) o["description"] = description;
  return o;
}
json arrayOf(json items) { return {{"type", "array"}, {"items", std::move(items)}}; }

using Names = std::vector<std::string>;

const Names& paperNames() {
  static const Names names(kCoordinateNames.begin(), kCoordinateNames.end());
  return names;
}

json coordinates(const Names& names, const char* description) {
  json p = json::object();
  for (const auto& name : names) p[name] = number();
  return object(std::move(p), description);
}
json timeSchema() { return object({{"sec", integer()}, {"nsec", integer()}}); }
json vector3() { return object({{"x", number()}, {"y", number()}, {"z", number()}}); }
json quaternion() { return object({{"x", number()}, {"y", number()}, {"z", number()}, {"w", number()}}); }
json poseSchema() { return object({{"position", vector3()}, {"orientation", quaternion()}}); }
json colorSchema() { return object({{"r", number()}, {"g", number()}, {"b", number()}, {"a", number()}}); }

json schemaDocument(const char* title, json properties) {
  json s = object(std::move(properties));
  s["$schema"] = "https://json-schema.org/draft/2020-12/schema";
  s["title"] = title;
  return s;
}

json stateSchema(const Names& names) {
  return schemaDocument("amsim.State",
                        {{"t", number()},
                         {"step", integer()},
                         {"xi", coordinates(names, "generalized coordinates (m, rad)")},
                         {"xi_dot", coordinates(names, "their rates")},
                         {"xi_ref", coordinates(names, "the reference")},
                         {"e", coordinates(names, "tracking error xi - xi_ref")}});
}

json controlSchema(const Names& names) {
  return schemaDocument("amsim.Control",
                        {{"t", number()},
                         {"step", integer()},
                         {"u", coordinates(names, "applied generalized force")},
                         {"f_hat", coordinates(names, "observer estimate of the disturbance")},
                         {"f", coordinates(names, "the true disturbance")},
                         {"s", coordinates(names, "sliding variables")},
                         {"c_hat", object({{"c1", number()}, {"c2", number()}, {"c3", number()}},
                                          "adaptive gains (ANFTSMC; zeros otherwise)")}});
}

json transformsSchema() {
  return schemaDocument(
      "foxglove.FrameTransforms",
      {{"transforms", arrayOf(object({{"timestamp", timeSchema()},
                                      {"parent_frame_id", string()},
                                      {"child_frame_id", string()},
                                      {"translation", vector3()},
                                      {"rotation", quaternion()}}))}});
}

json sceneSchema() {
  const json primitive = object({{"pose", poseSchema()}, {"size", vector3()}, {"color", colorSchema()}});
  const json cylinder = object({{"pose", poseSchema()},
                                {"size", vector3()},
                                {"bottom_scale", number()},
                                {"top_scale", number()},
                                {"color", colorSchema()}});
  const json arrow = object({{"pose", poseSchema()},
                             {"shaft_length", number()},
                             {"shaft_diameter", number()},
                             {"head_length", number()},
                             {"head_diameter", number()},
                             {"color", colorSchema()}});
  const json keyValue = object({{"key", string()}, {"value", string()}});
  const json entity = object({{"timestamp", timeSchema()},
                              {"frame_id", string()},
                              {"id", string()},
                              {"lifetime", timeSchema()},
                              {"frame_locked", boolean()},
                              {"metadata", arrayOf(keyValue)},
                              {"cubes", arrayOf(primitive)},
                              {"spheres", arrayOf(primitive)},
                              {"cylinders", arrayOf(cylinder)},
                              {"arrows", arrayOf(arrow)}});
  const json deletion = object({{"timestamp", timeSchema()}, {"type", integer()}, {"id", string()}});
  return schemaDocument("foxglove.SceneUpdate", {{"deletions", arrayOf(deletion)}, {"entities", arrayOf(entity)}});
}

json posesSchema() {
  return schemaDocument("foxglove.PosesInFrame",
                        {{"timestamp", timeSchema()}, {"frame_id", string()}, {"poses", arrayOf(poseSchema())}});
}

json logSchema() {
  json level = integer();
  level["description"] = "1 debug, 2 info, 3 warning, 4 error, 5 fatal";
  return schemaDocument("foxglove.Log", {{"timestamp", timeSchema()},
                                         {"level", level},
                                         {"message", string()},
                                         {"name", string()},
                                         {"file", string()},
                                         {"line", integer()}});
}

// --- payloads -------------------------------------------------------------------------

// A finite number, or nothing: JSON has no NaN and Lichtblick rejects null.
void put(json& o, const char* key, double v) {
  if (std::isfinite(v)) o[key] = v;
}

// Keyed by the vehicle's names; a vector longer than the names (never, for a session's
// own samples) has positional names beyond them.
json coordinatesOf(const VecN& v, const Names& names) {
  json o = json::object();
  for (int i = 0; i < v.size(); ++i) {
    const std::string label = i < static_cast<int>(names.size()) ? names[i] : coordinateLabel(i);
    put(o, label.c_str(), v[i]);
  }
  return o;
}

json stamp(double t) {
  const std::uint64_t ns = simTimeNs(t);
  return {{"sec", ns / 1000000000ull}, {"nsec", ns % 1000000000ull}};
}

json vec3(const Vec3& v) {
  json o = json::object();
  put(o, "x", v.x());
  put(o, "y", v.y());
  put(o, "z", v.z());
  return o;
}

json quat(const Mat3& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  json o = json::object();
  put(o, "x", q.x());
  put(o, "y", q.y());
  put(o, "z", q.z());
  put(o, "w", q.w());
  return o;
}

json pose(const Vec3& p, const Mat3& R = Mat3::Identity()) { return {{"position", vec3(p)}, {"orientation", quat(R)}}; }

json color(double r, double g, double b, double a) { return {{"r", r}, {"g", g}, {"b", b}, {"a", a}}; }

json transform(double t, const std::string& parent, const std::string& child, const Vec3& p, const Mat3& R) {
  return {{"timestamp", stamp(t)}, {"parent_frame_id", parent}, {"child_frame_id", child},
          {"translation", vec3(p)}, {"rotation", quat(R)}};
}

json entity(double t, const std::string& frame, const std::string& id) {
  return {{"timestamp", stamp(t)},
          {"frame_id", frame},
          {"id", id},
          {"lifetime", {{"sec", 0}, {"nsec", 0}}},
          {"frame_locked", true},
          {"metadata", json::array()},
          {"cubes", json::array()},
          {"spheres", json::array()},
          {"cylinders", json::array()},
          {"arrows", json::array()}};
}

std::string frameOf(std::string_view session_id, const char* frame) {
  return std::string(session_id) + "/" + frame;
}

template <class Law>
std::vector<GainParameter> parametersOf(const typename Law::Gains& gains) {
  std::vector<GainParameter> out;
  for (const auto& field : Law::gainTable()) {
    GainParameter p{std::string(field.name), field.per_coordinate != nullptr, {}};
    if (field.per_coordinate) {
      const VecN& v = gains.*(field.per_coordinate);
      p.values.assign(v.data(), v.data() + v.size());
    } else {
      p.values.push_back(gains.*(field.scalar));
    }
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace

std::string topicName(Topic topic, std::string_view id) {
  const std::string base = "/amsim/" + std::string(id);
  switch (topic) {
    case Topic::kState: return base + "/state";
    case Topic::kControl: return base + "/control";
    case Topic::kEvents: return base + "/events";
    case Topic::kScene: return base + "/scene";
    case Topic::kReferencePath: return base + "/reference_path";
    case Topic::kTransforms: return "/tf";
  }
  return base;
}

const char* schemaName(Topic topic) {
  switch (topic) {
    case Topic::kState: return "amsim.State";
    case Topic::kControl: return "amsim.Control";
    case Topic::kEvents: return "foxglove.Log";
    case Topic::kScene: return "foxglove.SceneUpdate";
    case Topic::kReferencePath: return "foxglove.PosesInFrame";
    case Topic::kTransforms: return "foxglove.FrameTransforms";
  }
  return "";
}

const std::string& schemaText(Topic topic) {
  static const std::string texts[] = {toText(stateSchema(paperNames())), toText(controlSchema(paperNames())), toText(logSchema()),
                                      toText(sceneSchema()), toText(posesSchema()),  toText(transformsSchema())};
  return texts[static_cast<int>(topic)];
}

std::string stateSchemaText(const std::vector<std::string>& names) { return toText(stateSchema(names)); }
std::string controlSchemaText(const std::vector<std::string>& names) { return toText(controlSchema(names)); }

const std::string& schemaText(Topic topic, const Vehicle& vehicle) {
  if (topic == Topic::kState) return vehicle.stateSchema();
  if (topic == Topic::kControl) return vehicle.controlSchema();
  return schemaText(topic);
}

std::uint64_t simTimeNs(double t) {
  if (!(t > 0.0)) return 0;
  return static_cast<std::uint64_t>(std::llround(t * 1e9));
}

std::string formatSimTime(double t) {
  if (!std::isfinite(t)) return "?";
  const bool negative = t < 0.0;
  const std::uint64_t ns = simTimeNs(negative ? -t : t);
  std::string text = (negative ? "-" : "") + std::to_string(ns / 1000000000ull);
  std::string fraction = std::to_string(ns % 1000000000ull);
  fraction.insert(0, 9 - fraction.size(), '0');
  while (!fraction.empty() && fraction.back() == '0') fraction.pop_back();
  if (!fraction.empty()) text += "." + fraction;
  return text;
}

std::string statePayload(const sim::Sample& s) { return statePayload(s, paperNames()); }
std::string controlPayload(const sim::Sample& s) { return controlPayload(s, paperNames()); }

std::string statePayload(const sim::Sample& s, const std::vector<std::string>& names) {
  json o = {{"step", s.step}};
  put(o, "t", s.t);
  o["xi"] = coordinatesOf(s.xi, names);
  o["xi_dot"] = coordinatesOf(s.xi_dot, names);
  o["xi_ref"] = coordinatesOf(s.xi_ref, names);
  o["e"] = coordinatesOf(s.e, names);
  return toText(o);
}

std::string controlPayload(const sim::Sample& s, const std::vector<std::string>& names) {
  json o = {{"step", s.step}};
  put(o, "t", s.t);
  o["u"] = coordinatesOf(s.u, names);
  o["f_hat"] = coordinatesOf(s.f_hat, names);
  o["f"] = coordinatesOf(s.f, names);
  o["s"] = coordinatesOf(s.s, names);
  json c = json::object();
  put(c, "c1", s.c_hat[0]);
  put(c, "c2", s.c_hat[1]);
  put(c, "c3", s.c_hat[2]);
  o["c_hat"] = std::move(c);
  return toText(o);
}

std::string transformsPayload(const Vehicle& vehicle, const sim::Sample& s, std::string_view id) {
  BodyPoses p;
  vehicle.poses(s.xi, p);
  const auto& frames = vehicle.frames();
  json transforms = json::array();
  // Each child relative to its parent, so composing them gives back the model's poses.
  for (const VehicleFrame& f : frames) {
    const std::string child = frameOf(id, f.name.c_str());
    if (f.parent < 0) {
      transforms.push_back(transform(s.t, "world", child, p.position[f.body], p.rotation[f.body]));
      continue;
    }
    const std::string parent = frameOf(id, frames[f.parent].name.c_str());
    if (f.fixed) {
      transforms.push_back(transform(s.t, parent, child, f.translation, f.rotation));
      continue;
    }
    const Mat3& R = p.rotation[f.parent];
    transforms.push_back(transform(s.t, parent, child, R.transpose() * (p.position[f.body] - p.position[f.parent]),
                                   R.transpose() * p.rotation[f.body]));
  }
  transforms.push_back(transform(s.t, "world", frameOf(id, "reference"), s.xi_ref.head<3>(),
                                 sim::rotationZYX(s.xi_ref[3], s.xi_ref[4], s.xi_ref[5])));
  return toText(json{{"transforms", std::move(transforms)}});
}

std::string scenePayload(const Vehicle& vehicle, std::string_view id, double t) {
  json entities = json::array();
  // One entity per body frame that has shapes (frame-locked: the transforms move it); the
  // root's is "<id>/body", as it always was.
  for (int body = 0; body < vehicle.bodies(); ++body) {
    const std::string& frame = vehicle.frames()[body].name;
    json e = entity(t, frameOf(id, frame.c_str()), body == 0 ? frameOf(id, "body") : frameOf(id, frame.c_str()));
    bool drawn = false;
    for (const SceneShape& sh : vehicle.shapes()) {
      if (sh.body != body) continue;
      drawn = true;
      const json rgba = color(sh.rgba[0], sh.rgba[1], sh.rgba[2], sh.rgba[3]);
      switch (sh.kind) {
        case SceneShape::Kind::kCube:
          e["cubes"].push_back({{"pose", pose(sh.translation, sh.rotation)}, {"size", vec3(sh.size)}, {"color", rgba}});
          break;
        case SceneShape::Kind::kSphere:
          e["spheres"].push_back({{"pose", pose(sh.translation, sh.rotation)}, {"size", vec3(sh.size)}, {"color", rgba}});
          break;
        case SceneShape::Kind::kCylinder:
          e["cylinders"].push_back({{"pose", pose(sh.translation, sh.rotation)},
                                    {"size", vec3(sh.size)},
                                    {"bottom_scale", 1.0},
                                    {"top_scale", 1.0},
                                    {"color", rgba}});
          break;
      }
    }
    if (drawn) entities.push_back(std::move(e));
  }
  // On the reference frame (/tf moves it with the sim time), at its origin.
  json marker = entity(t, frameOf(id, "reference"), frameOf(id, "reference"));
  marker["spheres"].push_back({{"pose", pose(Vec3::Zero())},
                               {"size", vec3(Vec3(0.08, 0.08, 0.08))},
                               {"color", color(0.2, 0.8, 0.3, 0.8)}});
  entities.push_back(std::move(marker));
  return toText(json{{"deletions", json::array()}, {"entities", std::move(entities)}});
}

double referencePathStep(const sim::Reference& reference, double span) {
  double h = span / 500;  // at least 500 poses over the span
  for (int i = 0; i < 6; ++i) {  // position and attitude: what a pose holds
    const sim::ReferenceTerm& term = reference.terms[i];
    using Kind = sim::ReferenceTerm::Kind;
    if (term.kind == Kind::kSinusoid && term.omega != 0.0 && term.amplitude != 0.0)
      h = std::min(h, 2 * M_PI / std::abs(term.omega) / kPathPosesPerPeriod);
    if (term.kind == Kind::kSmoothStep && term.duration > 0.0 && term.final_value != term.initial)
      h = std::min(h, term.duration / kPathPosesPerTransition);
  }
  return h;
}

std::string referencePathPayload(const sim::Scenario& scenario, double t) {
  const double run = std::isfinite(scenario.duration) ? scenario.duration : 60.0;
  const double h = referencePathStep(scenario.reference, run);
  const double end = std::min(run, h * (kMaxPathPoses - 1));
  std::vector<double> times;
  const auto steps = static_cast<std::int64_t>(std::ceil(end / h - 1e-9));
  for (std::int64_t k = 0; k < steps; ++k) times.push_back(static_cast<double>(k) * h);
  times.push_back(end);
  // A step jumps: a pose just before it and one at it, so the line turns a corner there.
  for (int i = 0; i < 6; ++i) {
    const sim::ReferenceTerm& term = scenario.reference.terms[i];
    if (term.kind != sim::ReferenceTerm::Kind::kStep || !(term.time > 0.0 && term.time < end)) continue;
    times.push_back(std::nextafter(term.time, 0.0));
    times.push_back(term.time);
  }
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end()), times.end());
  json poses = json::array();
  for (double at : times) {
    const ReferencePoint r = scenario.reference.at(at);
    poses.push_back(pose(r.pos.head<3>(), sim::rotationZYX(r.pos[3], r.pos[4], r.pos[5])));
  }
  return toText(json{{"timestamp", stamp(t)}, {"frame_id", "world"}, {"poses", std::move(poses)}});
}

std::string logPayload(const nlohmann::json& event, std::string_view id, double t) {
  const std::string type = event.value("type", "");
  int level = 2;
  std::string message;
  if (type == "state") {
    const std::string state = event.value("state", "");
    message = "session " + std::string(id) + " is " + state;
    if (event.contains("reason") && event["reason"].is_string() && !event["reason"].get<std::string>().empty())
      message += ": " + event["reason"].get<std::string>();
    if (state == "diverged" || state == "failed") level = 4;
  } else if (type == "command") {
    const nlohmann::json& c = event["command"];
    message = "command " + c.value("kind", std::string("?")) + " " + c.value("status", std::string("?")) +
              " at t = " + formatSimTime(c.value("t", 0.0)) + " s";
    if (c.contains("patch")) message += " " + io::toText(c["patch"]);
    if (c.contains("disturbance")) message += " " + io::toText(c["disturbance"]);
  } else if (type == "deleted") {
    message = "session " + std::string(id) + " deleted";
    level = 3;
  } else {
    message = io::toText(event);
  }
  return toText(json{{"timestamp", stamp(t)},
                     {"level", level},
                     {"message", message},
                     {"name", "amsim/" + std::string(id)},
                     {"file", ""},
                     {"line", 0}});
}

std::vector<GainParameter> gainParameters(const control::ControllerGains& gains) {
  return std::visit(
      [](const auto& g) {
        using G = std::decay_t<decltype(g)>;
        if constexpr (std::is_same_v<G, control::AnftsmcGains>) return parametersOf<control::Anftsmc>(g);
        else if constexpr (std::is_same_v<G, control::NftsmcGains>) return parametersOf<control::Nftsmc>(g);
        else return parametersOf<control::Smc>(g);
      },
      gains);
}

std::string parameterPrefix(std::string_view id) { return "/amsim/" + std::string(id) + "/gains/"; }

}  // namespace amsim::io::foxglove
