#include "server/io/scenario_json.hpp"

#include "server/io/json_read.hpp"
#include "server/io/urdf_model.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <span>
#include <string_view>

namespace amsim::io {

using sim::DisturbanceTerm;
using sim::ReferenceTerm;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// controller.discretization's names, indexed by control::Discretization.
constexpr std::array<std::string_view, 2> kDiscretizationNames = {"explicit", "implicit"};

// ---------------------------------------------------------------- gains

template <class Law>
Json gainsOf(const typename Law::Gains& gains) {
  Json out = Json::object();
  for (const auto& field : Law::gainTable()) {
    if (field.per_coordinate) out[std::string(field.name)] = compactCoordinates(gains.*(field.per_coordinate));
    else out[std::string(field.name)] = gains.*(field.scalar);
  }
  return out;
}

template <class Law>
typename Law::Gains patchGains(typename Law::Gains gains, const Json& patch, const std::string& path,
                               const std::vector<std::string>& names) {
  requireObject(patch, path);
  const auto& table = Law::gainTable();
  for (const auto& [key, value] : patch.items()) {
    const auto* field = [&]() -> const control::GainField<typename Law::Gains>* {
      for (const auto& f : table)
        if (f.name == key) return &f;
      return nullptr;
    }();
    if (!field) {
      std::string names;
      std::vector<std::string_view> candidates;
      for (const auto& f : table) {
        names += (candidates.empty() ? "" : ", ") + std::string(f.name);
        candidates.push_back(f.name);
      }
      const std::string guess = closestName(key, candidates);
      std::string message = "unknown gain '" + key + "'";
      if (!guess.empty()) message += " (did you mean '" + guess + "'?)";
      failField(joinPath(path, key), message + "; this controller's gains are: " + names, "unknown_field");
    }
    const std::string field_path = joinPath(path, key);
    if (field->per_coordinate)
      gains.*(field->per_coordinate) = readCoordinates(gains.*(field->per_coordinate), value, field_path, std::nullopt, names);
    else gains.*(field->scalar) = readNumber(value, field_path);
  }
  try {
    Law law(gains);  // the law's own rules (positivity, 1 < p/q < 2, ...)
  } catch (const Error& e) {
    failField(joinPath(path, e.path()), e.what(), "out_of_range");
  }
  return gains;
}

// ---------------------------------------------------------------- disturbance

const char* disturbanceKindName(DisturbanceTerm::Kind kind) {
  switch (kind) {
    case DisturbanceTerm::Kind::kSinusoid: return "sinusoid";
    case DisturbanceTerm::Kind::kConstant: return "constant";
    case DisturbanceTerm::Kind::kStep: return "step";
    case DisturbanceTerm::Kind::kGust: return "gust";
  }
  return "sinusoid";
}

DisturbanceTerm::Kind disturbanceKind(const Json& value, const std::string& path) {
  const std::string name = readString(value, path);
  if (name == "sinusoid") return DisturbanceTerm::Kind::kSinusoid;
  if (name == "constant") return DisturbanceTerm::Kind::kConstant;
  if (name == "step") return DisturbanceTerm::Kind::kStep;
  if (name == "gust") return DisturbanceTerm::Kind::kGust;
  failField(path, "unknown disturbance type '" + name + "'; expected sinusoid, constant, step or gust", "invalid_value");
}

Json disturbanceTermToJson(const DisturbanceTerm& d) {
  Json j = {{"type", disturbanceKindName(d.kind)}, {"amplitude", compactCoordinates(d.amplitude)}};
  if (d.kind == DisturbanceTerm::Kind::kSinusoid) {
    j["omega"] = compactCoordinates(d.omega);
    j["phase"] = compactCoordinates(d.phase);
  }
  if (d.kind == DisturbanceTerm::Kind::kGust) {
    j["correlation_time"] = d.correlation_time;
    j["seed"] = d.seed;
  }
  j["start"] = d.start;
  j["end"] = std::isfinite(d.end) ? Json(d.end) : Json(nullptr);
  return j;
}

// A term with no amplitude on `coordinates` coordinates.
DisturbanceTerm freshTerm(int coordinates) {
  DisturbanceTerm d;
  d.amplitude.setZero(coordinates);
  d.omega.setZero(coordinates);
  d.phase.setZero(coordinates);
  return d;
}

// A term merged onto `base`; a different "type" starts from a fresh term of that type.
DisturbanceTerm disturbanceTermFromJson(DisturbanceTerm base, const Json& j, const std::string& path,
                                        const std::vector<std::string>& names) {
  requireObject(j, path);
  if (j.contains("type")) {
    const auto kind = disturbanceKind(j["type"], joinPath(path, "type"));
    if (kind != base.kind) {
      base = freshTerm(static_cast<int>(base.amplitude.size()));
      base.kind = kind;
    }
  }
  switch (base.kind) {
    case DisturbanceTerm::Kind::kSinusoid:
      rejectUnknownKeys(j, path, {"type", "amplitude", "omega", "phase", "start", "end"});
      break;
    case DisturbanceTerm::Kind::kGust:
      rejectUnknownKeys(j, path, {"type", "amplitude", "correlation_time", "seed", "start", "end"});
      break;
    default:
      rejectUnknownKeys(j, path, {"type", "amplitude", "start", "end"});
  }
  if (j.contains("amplitude"))
    base.amplitude = readCoordinates(base.amplitude, j["amplitude"], joinPath(path, "amplitude"), std::nullopt, names);
  if (j.contains("omega")) base.omega = readCoordinates(base.omega, j["omega"], joinPath(path, "omega"), std::nullopt, names);
  if (j.contains("phase")) base.phase = readCoordinates(base.phase, j["phase"], joinPath(path, "phase"), std::nullopt, names);
  if (j.contains("start")) base.start = readNumber(j["start"], joinPath(path, "start"));
  if (j.contains("end")) base.end = j["end"].is_null() ? kInf : readNumber(j["end"], joinPath(path, "end"));
  if (j.contains("correlation_time"))
    base.correlation_time = readNumber(j["correlation_time"], joinPath(path, "correlation_time"));
  if (j.contains("seed")) {
    const long long seed = readInteger(j["seed"], joinPath(path, "seed"));
    if (seed < 0) failField(joinPath(path, "seed"), "expected a whole number >= 0", "out_of_range");
    base.seed = static_cast<std::uint64_t>(seed);
  }
  if (base.end < base.start)
    failField(joinPath(path, "end"), "end (" + showValue(j.value("end", Json(base.end))) + ") is before start", "out_of_range");
  if (base.kind == DisturbanceTerm::Kind::kGust && !(base.correlation_time > 0.0))
    failField(joinPath(path, "correlation_time"), "expected a number > 0", "out_of_range");
  return base;
}

// An array replaces the list; an object keyed by index patches terms (appending at count).
sim::Disturbance patchDisturbance(sim::Disturbance base, const Json& j, const std::string& path,
                                  const std::vector<std::string>& names) {
  const int n = base.coordinates;
  if (j.is_array()) {
    if (j.size() > sim::Disturbance::kMaxTerms)
      failField(path, "at most " + std::to_string(sim::Disturbance::kMaxTerms) + " disturbance terms, got " +
                          std::to_string(j.size()),
                "invalid_length");
    sim::Disturbance out;
    out.coordinates = n;
    out.count = static_cast<int>(j.size());
    for (int k = 0; k < out.count; ++k)
      out.terms[k] = disturbanceTermFromJson(freshTerm(n), j[k], joinPath(path, std::to_string(k)), names);
    return out;
  }
  if (j.is_object()) {
    for (const auto& [key, value] : j.items()) {
      const bool is_index = !key.empty() && key.size() <= 3 && std::all_of(key.begin(), key.end(), ::isdigit);
      const long long k = is_index ? std::stoll(key) : -1;
      if (k < 0 || k > base.count || k >= sim::Disturbance::kMaxTerms)
        failField(joinPath(path, key), "expected a term index from 0 to " + std::to_string(base.count), "unknown_field");
      base.terms[k] = disturbanceTermFromJson(k < base.count ? base.terms[k] : freshTerm(n), value, joinPath(path, key), names);
      if (k == base.count) ++base.count;
    }
    return base;
  }
  failField(path, "expected an array of disturbance terms, got " + showValue(j), "invalid_type");
}

// ---------------------------------------------------------------- reference

Json referenceTermToJson(const ReferenceTerm& r) {
  switch (r.kind) {
    case ReferenceTerm::Kind::kConstant: return {{"type", "constant"}, {"value", r.value}};
    case ReferenceTerm::Kind::kStep:
      return {{"type", "step"}, {"initial", r.initial}, {"final", r.final_value}, {"time", r.time}};
    case ReferenceTerm::Kind::kSmoothStep:
      return {{"type", "smooth_step"}, {"initial", r.initial}, {"final", r.final_value}, {"time", r.time},
              {"duration", r.duration}};
    case ReferenceTerm::Kind::kSinusoid:
      return {{"type", "sinusoid"}, {"offset", r.offset}, {"amplitude", r.amplitude}, {"omega", r.omega},
              {"phase", r.phase}};
  }
  return nullptr;
}

ReferenceTerm referenceTermFromJson(ReferenceTerm base, const Json& j, const std::string& path) {
  if (j.is_number()) return ReferenceTerm::constant(readNumber(j, path));  // shorthand
  requireObject(j, path);
  if (j.contains("type")) {
    const std::string name = readString(j["type"], joinPath(path, "type"));
    ReferenceTerm::Kind kind;
    if (name == "constant") kind = ReferenceTerm::Kind::kConstant;
    else if (name == "step") kind = ReferenceTerm::Kind::kStep;
    else if (name == "smooth_step") kind = ReferenceTerm::Kind::kSmoothStep;
    else if (name == "sinusoid") kind = ReferenceTerm::Kind::kSinusoid;
    else
      failField(joinPath(path, "type"), "unknown reference type '" + name +
                                            "'; expected constant, step, smooth_step or sinusoid",
                "invalid_value");
    if (kind != base.kind) {
      base = ReferenceTerm{};
      base.kind = kind;
    }
  }
  auto num = [&](const char* key, double& field) {
    if (j.contains(key)) field = readNumber(j[key], joinPath(path, key));
  };
  switch (base.kind) {
    case ReferenceTerm::Kind::kConstant:
      rejectUnknownKeys(j, path, {"type", "value"});
      num("value", base.value);
      break;
    case ReferenceTerm::Kind::kStep:
      rejectUnknownKeys(j, path, {"type", "initial", "final", "time"});
      num("initial", base.initial), num("final", base.final_value), num("time", base.time);
      break;
    case ReferenceTerm::Kind::kSmoothStep:
      rejectUnknownKeys(j, path, {"type", "initial", "final", "time", "duration"});
      num("initial", base.initial), num("final", base.final_value), num("time", base.time);
      num("duration", base.duration);
      if (!(base.duration > 0.0)) failField(joinPath(path, "duration"), "expected a number > 0", "out_of_range");
      break;
    case ReferenceTerm::Kind::kSinusoid:
      rejectUnknownKeys(j, path, {"type", "offset", "amplitude", "omega", "phase"});
      num("offset", base.offset), num("amplitude", base.amplitude), num("omega", base.omega);
      num("phase", base.phase);
      break;
  }
  return base;
}

// ---------------------------------------------------------------- model

sim::LinkParams linkFromJson(sim::LinkParams base, const Json& j, const std::string& path) {
  requireObject(j, path);
  rejectUnknownKeys(j, path, {"mass", "length", "inertia", "com_fraction"});
  if (j.contains("mass")) base.mass = readNumber(j["mass"], joinPath(path, "mass"));
  if (j.contains("length")) base.length = readNumber(j["length"], joinPath(path, "length"));
  if (j.contains("inertia")) base.inertia = readVec3(base.inertia, j["inertia"], joinPath(path, "inertia"));
  if (j.contains("com_fraction")) base.com_fraction = readNumber(j["com_fraction"], joinPath(path, "com_fraction"));
  return base;
}

// Two-element arrays (links, joint axes): an array of 2 replaces/merges each element; an
// object keyed "0"/"1" patches one.
template <class T, class ReadElement>
void patchPair(std::array<T, 2>& pair, const Json& j, const std::string& path, ReadElement read) {
  if (j.is_array()) {
    if (j.size() != 2) failField(path, "expected 2 elements, got " + std::to_string(j.size()), "invalid_length");
    for (int i = 0; i < 2; ++i) pair[i] = read(pair[i], j[i], joinPath(path, std::to_string(i)));
    return;
  }
  if (j.is_object()) {
    for (const auto& [key, value] : j.items()) {
      if (key != "0" && key != "1") failField(joinPath(path, key), "expected index 0 or 1", "unknown_field");
      const int i = key == "0" ? 0 : 1;
      pair[i] = read(pair[i], value, joinPath(path, key));
    }
    return;
  }
  failField(path, "expected an array of 2, got " + showValue(j), "invalid_type");
}

sim::ModelParams modelFromJson(sim::ModelParams m, const Json& j, const std::string& path) {
  requireObject(j, path);
  rejectUnknownKeys(j, path, {"gravity", "base", "mount_offset", "joint_axes", "links"});
  if (j.contains("gravity")) m.gravity = readNumber(j["gravity"], joinPath(path, "gravity"));
  if (j.contains("base")) {
    const Json& b = j["base"];
    const std::string bp = joinPath(path, "base");
    requireObject(b, bp);
    rejectUnknownKeys(b, bp, {"mass", "inertia"});
    if (b.contains("mass")) m.base_mass = readNumber(b["mass"], joinPath(bp, "mass"));
    if (b.contains("inertia")) m.base_inertia = readVec3(m.base_inertia, b["inertia"], joinPath(bp, "inertia"));
  }
  if (j.contains("mount_offset"))
    m.mount_offset = readVec3(m.mount_offset, j["mount_offset"], joinPath(path, "mount_offset"));
  if (j.contains("joint_axes"))
    patchPair(m.joint_axes, j["joint_axes"], joinPath(path, "joint_axes"),
              [](const Vec3& base, const Json& v, const std::string& p) { return readVec3(base, v, p); });
  if (j.contains("links")) patchPair(m.links, j["links"], joinPath(path, "links"), linkFromJson);
  return m;
}

Json modelToJson(const sim::ModelParams& m) {
  Json links = Json::array();
  for (const auto& l : m.links)
    links.push_back({{"mass", l.mass}, {"length", l.length}, {"inertia", vec3Array(l.inertia)},
                     {"com_fraction", l.com_fraction}});
  return {{"gravity", m.gravity},
          {"base", {{"mass", m.base_mass}, {"inertia", vec3Array(m.base_inertia)}}},
          {"mount_offset", vec3Array(m.mount_offset)},
          {"joint_axes", Json::array({vec3Array(m.joint_axes[0]), vec3Array(m.joint_axes[1])})},
          {"links", links}};
}

// The "model" section: the paper parameters (modelFromJson), or a URDF (model.urdf, a file;
// model.urdf_text, the text) with at most model.gravity beside it.
void modelSectionFromJson(sim::Scenario& s, const Json& j, const ScenarioReadOptions& options) {
  requireObject(j, "model");
  rejectUnknownKeys(j, "model", {"gravity", "base", "mount_offset", "joint_axes", "links", "urdf", "urdf_text"});
  const bool has_path = j.contains("urdf"), has_text = j.contains("urdf_text");
  if (!has_path && !has_text) {
    s.model = modelFromJson(s.model, j, "model");
    return;
  }
  if (has_path && has_text)
    failField("model.urdf_text", "give model.urdf (a file) or model.urdf_text (the URDF itself), not both",
              "invalid_value");
  const std::string field = has_path ? "model.urdf" : "model.urdf_text";
  for (const char* key : {"base", "mount_offset", "joint_axes", "links"})
    if (j.contains(key))
      failField(joinPath("model", key),
                "cannot be combined with " + field + ": the URDF defines the vehicle (only model.gravity may be given with it)",
                "invalid_value");
  const double gravity = j.contains("gravity") ? readNumber(j["gravity"], "model.gravity") : s.model.gravity;
  if (!std::isfinite(gravity) || gravity < 0.0)
    failField("model.gravity", "must be finite and >= 0, got " + showValue(gravity), "out_of_range");
  const std::string value = readString(j[has_path ? "urdf" : "urdf_text"], field);
  if (value.empty()) failField(field, "empty (expected " + std::string(has_path ? "a path" : "the URDF text") + ")", "invalid_value");
  if (has_path && !options.read_files)
    failField(field, "a file is not read here (the server reads no file a client names); "
                     "give the URDF itself as model.urdf_text",
              "invalid_value");
  sim::UrdfVehicle vehicle;
  sim::RigidBodyTree tree;
  sim::ModelParams params;
  params.gravity = gravity;
  try {
    tree = has_path ? loadUrdfFile(value) : treeFromUrdf(value, "model.urdf_text");
    tree.gravity = gravity;
    if (auto closed = sim::paramsFromTree(tree)) {
      params = *closed;
      vehicle.closed_form = true;
    }
  } catch (const Error& e) {  // the loader's message starts with the file (or model.urdf_text)
    const std::string message = e.what();
    throw Error(e.kind(), e.code(), message.rfind(field + ":", 0) == 0 ? message : field + ": " + message, field);
  }
  (has_path ? vehicle.path : vehicle.text) = value;
  vehicle.tree = std::make_shared<const sim::RigidBodyTree>(std::move(tree));
  s.model = params;
  s.urdf = std::move(vehicle);
}

// ---------------------------------------------------------------- controller

sim::ObserverSettings defaultObserver(control::ControllerType type) {
  sim::ObserverSettings o;
  o.enabled = type == control::ControllerType::kAnftsmc;  // the paper's baselines have no observer
  return o;
}

control::ControllerType controllerTypeFromJson(const Json& v, const std::string& path) {
  const std::string name = readString(v, path);
  if (auto type = control::controllerFromName(name)) return *type;
  failField(path, "unknown controller '" + name + "'; expected anftsmc, nftsmc, smc or external", "unknown_controller");
}

// One of `names` (in order: the enum's values 0, 1, ...), or a field error listing them.
template <class Enum>
Enum readChoice(const Json& v, const std::string& path, std::span<const std::string_view> names) {
  const std::string name = readString(v, path);
  int i = 0;
  std::string listed;
  for (const std::string_view n : names) {
    if (name == n) return static_cast<Enum>(i);
    listed += (i ? ", " : "") + std::string("\"") + std::string(n) + "\"";
    ++i;
  }
  failField(path, path + " must be one of " + listed + ", got \"" + name + "\"", "invalid_value");
}

void externalFromJson(sim::ExternalControlSettings& x, const Json& j, const std::string& path) {
  requireObject(j, path);
  rejectUnknownKeys(j, path, {"transport", "sync", "timeout", "on_timeout"});
  if (j.contains("transport"))
    x.transport = readChoice<sim::ControlTransport>(j["transport"], joinPath(path, "transport"), sim::kControlTransportNames);
  if (j.contains("sync")) x.sync = readChoice<sim::ControlSync>(j["sync"], joinPath(path, "sync"), sim::kControlSyncNames);
  if (j.contains("timeout")) x.timeout = readNumber(j["timeout"], joinPath(path, "timeout"));
  if (j.contains("on_timeout"))
    x.on_timeout = readChoice<sim::ControlTimeoutAction>(j["on_timeout"], joinPath(path, "on_timeout"),
                                                         sim::kControlTimeoutActionNames);
}

void controllerFromJson(sim::ControllerSettings& c, const Json& j, const std::string& path,
                        const std::vector<std::string>& names) {
  const int n = static_cast<int>(names.size());
  requireObject(j, path);
  rejectUnknownKeys(j, path, {"type", "gains", "observer", "sample_period", "external", "discretization"});
  // The discretization is the sampling's, not a law's gains: another law keeps it.
  const control::Discretization discretization = c.discretization;
  if (j.contains("type") && j["type"].is_string() && j["type"].get<std::string>() == "external") {
    if (!c.external) {  // from a built-in law: the observer is off unless asked for
      c = sim::ControllerSettings{};
      c.observer.enabled = false;
      c.external.emplace();
    }
    if (j.contains("gains"))
      failField(joinPath(path, "gains"), "an external controller has no gains here: its law sets them", "unknown_field");
  } else if (j.contains("type")) {
    const control::ControllerType type = controllerTypeFromJson(j["type"], joinPath(path, "type"));
    if (c.external || type != control::gainsType(c.gains)) {  // another law: start from its defaults
      c = sim::ControllerSettings{};
      c.gains = control::defaultGains(type, n);
      c.observer = defaultObserver(type);
    }
  }
  c.discretization = discretization;
  if (j.contains("discretization"))
    c.discretization = readChoice<control::Discretization>(j["discretization"], joinPath(path, "discretization"),
                                                           kDiscretizationNames);
  if (j.contains("external")) {
    if (!c.external)
      failField(joinPath(path, "external"), "controller.external needs controller.type = \"external\"", "invalid_value");
    externalFromJson(*c.external, j["external"], joinPath(path, "external"));
  }
  if (j.contains("gains")) c.gains = gainsFromJson(c.gains, j["gains"], joinPath(path, "gains"), names);
  if (j.contains("observer")) {
    const Json& o = j["observer"];
    const std::string op = joinPath(path, "observer");
    requireObject(o, op);
    rejectUnknownKeys(o, op, {"enabled", "bandwidth", "Y"});
    if (o.contains("enabled")) c.observer.enabled = readBool(o["enabled"], joinPath(op, "enabled"));
    if (o.contains("bandwidth")) c.observer.bandwidth = readNumber(o["bandwidth"], joinPath(op, "bandwidth"));
    if (o.contains("Y")) {
      if (o["Y"].is_null()) c.observer.Y.reset();
      else c.observer.Y = readCoordinates(c.observer.Y.value_or(VecN::Ones(n)), o["Y"], joinPath(op, "Y"), std::nullopt, names);
    }
  }
  if (j.contains("sample_period"))
    c.sample_period = readNumber(j["sample_period"], joinPath(path, "sample_period"));
}

// The inverse: null when no input has one, one number when all are equal, else one value
// per coordinate with null for none.
Json actuatorVectorToJson(const VecN& v, double none) {
  bool any = false;
  for (int i = 0; i < v.size(); ++i) any = any || v[i] != none;
  if (!any) return nullptr;
  if (v.isConstant(v[0])) return v[0];
  Json out = Json::array();
  for (int i = 0; i < v.size(); ++i) out.push_back(v[i] == none ? Json(nullptr) : Json(v[i]));
  return out;
}

// ---------------------------------------------------------------- the scenario's other sections
// Each reads its section of a scenario document onto what the preset gave; error paths are
// from the document's root.

void integratorFromJson(sim::IntegratorSettings& integrator, const Json& j) {
  requireObject(j, "integrator");
  rejectUnknownKeys(j, "integrator", {"type", "rtol", "atol", "max_substeps"});
  if (j.contains("type")) {
    const std::string t = readString(j["type"], "integrator.type");
    if (t == "rk4") integrator.type = sim::IntegratorType::kRk4;
    else if (t == "dopri5") integrator.type = sim::IntegratorType::kDopri5;
    else failField("integrator.type", "unknown integrator '" + t + "'; expected rk4 or dopri5", "invalid_value");
  }
  if (j.contains("rtol")) integrator.rtol = readNumber(j["rtol"], "integrator.rtol");
  if (j.contains("atol")) integrator.atol = readNumber(j["atol"], "integrator.atol");
  if (j.contains("max_substeps")) {
    const long long n = readInteger(j["max_substeps"], "integrator.max_substeps");
    if (n < 1 || n > 100000000) failField("integrator.max_substeps", "expected a whole number from 1 to 1e8", "out_of_range");
    integrator.max_substeps = static_cast<int>(n);
  }
}

void uncertaintyFromJson(sim::NominalScales& nominal, const Json& j) {
  requireObject(j, "uncertainty");
  rejectUnknownKeys(j, "uncertainty", {"M_scale", "C_scale", "G_scale"});
  if (j.contains("M_scale")) nominal.M_scale = readNumber(j["M_scale"], "uncertainty.M_scale");
  if (j.contains("C_scale")) nominal.C_scale = readNumber(j["C_scale"], "uncertainty.C_scale");
  if (j.contains("G_scale")) nominal.G_scale = readNumber(j["G_scale"], "uncertainty.G_scale");
}

// An object keyed by coordinate name; each term patches that coordinate's reference.
void referenceFromJson(sim::Reference& reference, const Json& j, const std::vector<std::string>& names) {
  requireObject(j, "reference");
  for (const auto& [key, value] : j.items()) {
    const int i = coordinateIndex(key, reference.count, names);
    if (i < 0) {
      std::string expected;
      for (const std::string& name : names) expected += (expected.empty() ? "" : ", ") + name;
      failField(joinPath("reference", key), "unknown coordinate '" + key + "'; expected " + expected, "unknown_field");
    }
    reference.terms[i] = referenceTermFromJson(reference.terms[i], value, joinPath("reference", key));
  }
}

void initialFromJson(sim::Scenario& s, const Json& j, const std::vector<std::string>& names) {
  requireObject(j, "initial");
  rejectUnknownKeys(j, "initial", {"xi", "xi_dot"});
  if (j.contains("xi")) s.xi0 = readCoordinates(s.xi0, j["xi"], "initial.xi", std::nullopt, names);
  if (j.contains("xi_dot")) s.xi_dot0 = readCoordinates(s.xi_dot0, j["xi_dot"], "initial.xi_dot", std::nullopt, names);
}

// null in a limit means none (infinite); null in a time constant means no lag (0).
void actuatorsFromJson(sim::ActuatorSettings& a, const Json& j, const std::vector<std::string>& names) {
  requireObject(j, "actuators");
  rejectUnknownKeys(j, "actuators", {"limits", "rate_limits", "time_constants"});
  if (j.contains("limits")) a.limits = readCoordinates(a.limits, j["limits"], "actuators.limits", kInf, names);
  if (j.contains("rate_limits"))
    a.rate_limits = readCoordinates(a.rate_limits, j["rate_limits"], "actuators.rate_limits", kInf, names);
  if (j.contains("time_constants"))
    a.time_constants = readCoordinates(a.time_constants, j["time_constants"], "actuators.time_constants", 0.0, names);
}

void metricsFromJson(sim::MetricsSettings& metrics, const Json& j, const std::vector<std::string>& names) {
  requireObject(j, "metrics");
  rejectUnknownKeys(j, "metrics", {"chattering_window_start", "settling_tolerance"});
  if (j.contains("chattering_window_start"))
    metrics.chattering_window_start = readNumber(j["chattering_window_start"], "metrics.chattering_window_start");
  if (j.contains("settling_tolerance"))
    metrics.settling_tolerance =
        readCoordinates(metrics.settling_tolerance, j["settling_tolerance"], "metrics.settling_tolerance", std::nullopt, names);
}

void divergenceFromJson(sim::DivergenceSettings& divergence, const Json& j) {
  requireObject(j, "divergence");
  rejectUnknownKeys(j, "divergence", {"max_abs_state"});
  if (j.contains("max_abs_state")) divergence.max_abs_state = readNumber(j["max_abs_state"], "divergence.max_abs_state");
}

}  // namespace

// ---------------------------------------------------------------- public

Json gainsToJson(const control::ControllerGains& gains) {
  return std::visit(
      [](const auto& g) -> Json {
        using G = std::decay_t<decltype(g)>;
        if constexpr (std::is_same_v<G, control::AnftsmcGains>) return gainsOf<control::Anftsmc>(g);
        else if constexpr (std::is_same_v<G, control::NftsmcGains>) return gainsOf<control::Nftsmc>(g);
        else return gainsOf<control::Smc>(g);
      },
      gains);
}

control::ControllerGains gainsFromJson(const control::ControllerGains& base, const Json& patch, const std::string& path,
                                       const std::vector<std::string>& names) {
  return std::visit(
      [&](const auto& g) -> control::ControllerGains {
        using G = std::decay_t<decltype(g)>;
        if constexpr (std::is_same_v<G, control::AnftsmcGains>) return patchGains<control::Anftsmc>(g, patch, path, names);
        else if constexpr (std::is_same_v<G, control::NftsmcGains>) return patchGains<control::Nftsmc>(g, patch, path, names);
        else return patchGains<control::Smc>(g, patch, path, names);
      },
      base);
}

Json disturbanceToJson(const sim::Disturbance& d) {
  Json terms = Json::array();
  for (int k = 0; k < d.count; ++k) terms.push_back(disturbanceTermToJson(d.terms[k]));
  return terms;
}

sim::Disturbance disturbanceFromJson(const Json& terms, const std::string& path, int coordinates,
                                     const std::vector<std::string>& names) {
  if (!terms.is_array()) failField(path, "expected an array of disturbance terms (use [] for none), got " + showValue(terms), "invalid_type");
  sim::Disturbance none;
  none.coordinates = coordinates;
  return patchDisturbance(none, terms, path, names);
}

void resolveScenarioPaths(Json& doc, const std::string& directory) {
  if (directory.empty() || !doc.is_object() || !doc.contains("model") || !doc["model"].is_object()) return;
  Json& model = doc["model"];
  if (!model.contains("urdf") || !model["urdf"].is_string()) return;
  const std::filesystem::path path = model["urdf"].get<std::string>();
  if (path.empty() || path.is_absolute()) return;
  model["urdf"] = (std::filesystem::path(directory) / path).lexically_normal().string();
}

sim::Scenario scenarioFromJson(const Json& doc, const ScenarioReadOptions& options) {
  requireObject(doc, "");
  rejectUnknownKeys(doc, "", {"preset", "name", "description", "duration", "dt", "integrator", "model",
                              "uncertainty", "disturbance", "reference", "initial", "controller", "actuators",
                              "metrics", "divergence"});
  const std::string preset = doc.contains("preset") ? readString(doc["preset"], "preset") : "paper";
  if (!isPreset(preset)) {
    std::string names;
    for (const auto& n : presetNames()) names += (names.empty() ? "" : ", ") + n;
    failField("preset", "unknown preset '" + preset + "'; expected one of: " + names, "unknown_preset");
  }
  sim::Scenario s = presetScenario(preset);

  if (doc.contains("name")) s.name = readString(doc["name"], "name");
  if (doc.contains("description")) s.description = readString(doc["description"], "description");
  if (doc.contains("duration")) s.duration = doc["duration"].is_null() ? kInf : readNumber(doc["duration"], "duration");
  if (doc.contains("dt")) s.dt = readNumber(doc["dt"], "dt");
  if (doc.contains("integrator")) integratorFromJson(s.integrator, doc["integrator"]);
  if (doc.contains("model")) modelSectionFromJson(s, doc["model"], options);
  // The vehicle decides the coordinates: the preset's per-coordinate settings take its
  // count (by the paper's rules) before the sections patch them by its names.
  sim::resizeDefaultsToVehicle(s);
  const std::vector<std::string> names = sim::coordinateNames(s);
  if (doc.contains("uncertainty")) uncertaintyFromJson(s.nominal, doc["uncertainty"]);
  if (doc.contains("disturbance")) s.disturbance = patchDisturbance(s.disturbance, doc["disturbance"], "disturbance", names);
  if (doc.contains("reference")) referenceFromJson(s.reference, doc["reference"], names);
  if (doc.contains("initial")) initialFromJson(s, doc["initial"], names);
  if (doc.contains("controller")) controllerFromJson(s.controller, doc["controller"], "controller", names);
  if (doc.contains("actuators")) actuatorsFromJson(s.actuators, doc["actuators"], names);
  if (doc.contains("metrics")) metricsFromJson(s.metrics, doc["metrics"], names);
  if (doc.contains("divergence")) divergenceFromJson(s.divergence, doc["divergence"]);

  sim::validateScenario(s);  // throws rangeError (code "out_of_range") naming the field
  return s;
}

namespace {

Json controllerToJson(const sim::ControllerSettings& c, Json observer) {
  if (!c.external)
    return {{"type", control::controllerName(control::gainsType(c.gains))},
            {"gains", gainsToJson(c.gains)},
            {"observer", std::move(observer)},
            {"sample_period", c.sample_period},
            {"discretization", std::string(kDiscretizationNames[static_cast<int>(c.discretization)])}};
  const sim::ExternalControlSettings& x = *c.external;
  return {{"type", "external"},
          {"external",
           {{"transport", std::string(sim::controlChoiceName(x.transport))},
            {"sync", std::string(sim::controlChoiceName(x.sync))},
            {"timeout", x.timeout},
            {"on_timeout", std::string(sim::controlChoiceName(x.on_timeout))}}},
          {"observer", std::move(observer)},
          {"sample_period", c.sample_period}};
}

}  // namespace

Json scenarioToJson(const sim::Scenario& s) {
  Json reference = Json::object();
  const std::vector<std::string> names = sim::coordinateNames(s);
  for (int i = 0; i < s.reference.count; ++i) reference[names[i]] = referenceTermToJson(s.reference.terms[i]);
  Json observer = {{"enabled", s.controller.observer.enabled}, {"bandwidth", s.controller.observer.bandwidth}};
  observer["Y"] = s.controller.observer.Y ? coordinateArray(*s.controller.observer.Y) : Json(nullptr);
  return {
      {"name", s.name},
      {"description", s.description},
      {"duration", std::isfinite(s.duration) ? Json(s.duration) : Json(nullptr)},
      {"dt", s.dt},
      {"integrator",
       {{"type", s.integrator.type == sim::IntegratorType::kRk4 ? "rk4" : "dopri5"},
        {"rtol", s.integrator.rtol},
        {"atol", s.integrator.atol},
        {"max_substeps", s.integrator.max_substeps}}},
      {"model", !s.urdf ? modelToJson(s.model)
                        : s.urdf->path.empty() ? Json{{"gravity", s.model.gravity}, {"urdf_text", s.urdf->text}}
                                               : Json{{"gravity", s.model.gravity}, {"urdf", s.urdf->path}}},
      {"uncertainty", {{"M_scale", s.nominal.M_scale}, {"C_scale", s.nominal.C_scale}, {"G_scale", s.nominal.G_scale}}},
      {"disturbance", disturbanceToJson(s.disturbance)},
      {"reference", reference},
      {"initial", {{"xi", coordinateArray(s.xi0)}, {"xi_dot", coordinateArray(s.xi_dot0)}}},
      {"controller", controllerToJson(s.controller, observer)},
      {"actuators",
       {{"limits", actuatorVectorToJson(s.actuators.limits, kInf)},
        {"rate_limits", actuatorVectorToJson(s.actuators.rate_limits, kInf)},
        {"time_constants", actuatorVectorToJson(s.actuators.time_constants, 0.0)}}},
      {"metrics",
       {{"chattering_window_start", s.metrics.chattering_window_start},
        {"settling_tolerance", compactCoordinates(s.metrics.settling_tolerance)}}},
      {"divergence", {{"max_abs_state", s.divergence.max_abs_state}}},
  };
}

}  // namespace amsim::io
