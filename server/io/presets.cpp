// The built-in scenarios: the paper's (model.md's reading), its gains exactly as printed,
// its geometry with 0.15 m links, both at a converged step, the paper scenario on a
// vehicle with actuator limits, and the model scenarios of models/ (URDF vehicles). The interactive presets keep dt = 1e-4 s so real-time
// sessions stay possible; the converged ones use the step docs/reproduction.md chose with
// the convergence check.
#include "server/io/model_files.hpp"
#include "server/io/scenario_json.hpp"

#include <algorithm>

namespace amsim::io {

namespace {

struct Preset {
  const char* name;
  sim::Scenario (*make)();
};

sim::Scenario paper() {
  sim::Scenario s;  // the defaults are the paper's scenario (docs/model.md)
  s.name = "paper";
  s.description =
      "Xu et al. 2023 section 6: Table 1 parameters (l = 0.015 m), 20% model error, "
      "f = sin(1 + 0.5 t), ANFTSMC+NDO with a = 5, b = 15 (r = 1/3), RK4 at dt = 1e-4 s, 10 s";
  return s;
}

sim::Scenario paperPrinted() {
  sim::Scenario s = paper();
  s.name = "paper-printed";
  s.description =
      "the paper scenario with the gains exactly as printed (a = 15, b = 5, r = 3); diverges "
      "within milliseconds under the 20% model error (see docs/reproduction.md)";
  auto& g = std::get<control::AnftsmcGains>(s.controller.gains);
  g.a = VecN::Constant(kDof, 15.0);
  g.b = VecN::Constant(kDof, 5.0);
  return s;
}

sim::Scenario paperL015() {
  sim::Scenario s = paper();
  s.name = "paper-l015";
  s.description = "the paper scenario with links of 0.15 m (the printed 0.015 m is implausibly short)";
  s.model.links[0].length = 0.15;
  s.model.links[1].length = 0.15;
  return s;
}

// The step at which every RMS above 1e-4 moves by less than 1% when dt is refined
// (docs/reproduction.md shows the check).
constexpr double kConvergedDt = 5e-6;

sim::Scenario paperConverged() {
  sim::Scenario s = paper();
  s.name = "paper-converged";
  s.description = "the paper scenario at dt = 5e-6 s, where its metrics are converged (batch runs; 20x "
                  "slower than the interactive paper preset)";
  s.dt = kConvergedDt;
  return s;
}

sim::Scenario paperL015Converged() {
  sim::Scenario s = paperL015();
  s.name = "paper-l015-converged";
  s.description = "the paper scenario with 0.15 m links at dt = 5e-6 s, where its metrics are converged";
  s.dt = kConvergedDt;
  return s;
}

// The interactive presets with the implicit discretization of the law's reaching term
// (docs/model.md): the same step as `paper`, converged where the explicit law is not.
sim::Scenario paperImplicit() {
  sim::Scenario s = paper();
  s.name = "paper-implicit";
  s.description = "the paper scenario at dt = 1e-4 s with controller.discretization = \"implicit\" (the "
                  "reaching term evaluated at the next sample; interactive and converged, see docs/reproduction.md)";
  s.controller.discretization = control::Discretization::kImplicit;
  return s;
}

sim::Scenario paperL015Implicit() {
  sim::Scenario s = paperL015();
  s.name = "paper-l015-implicit";
  s.description = "the paper scenario with 0.15 m links at dt = 1e-4 s with controller.discretization = "
                  "\"implicit\"";
  s.controller.discretization = control::Discretization::kImplicit;
  return s;
}

// Limits of a 2 kg quadrotor with a small two-servo arm (the reasoning is in
// docs/reproduction.md): thrust-to-weight 2, a 30 degree tilt for lateral force, 0.225 m
// rotor arms, a rotor torque-to-thrust ratio of 0.016 m, 1.5 N m servos; rotor lag 30 ms.
sim::Scenario paperLimited() {
  sim::Scenario s = paper();
  s.name = "paper-limited";
  s.description = "the paper scenario on a vehicle with actuator limits: |u_x|, |u_y| <= 20 N, |u_z| <= 41 N, "
                  "roll/pitch 2.3 N m, yaw 0.33 N m, joints 1.5 N m, rotor lag 30 ms";
  s.actuators.limits << 20.0, 20.0, 41.0, 2.3, 2.3, 0.33, 1.5, 1.5;
  s.actuators.rate_limits << 400.0, 400.0, 400.0, 46.0, 46.0, 6.6, 150.0, 150.0;
  s.actuators.time_constants << 0.03, 0.03, 0.03, 0.03, 0.03, 0.03, 0.005, 0.005;
  return s;
}

constexpr Preset kPresets[] = {
    {"paper", paper},
    {"paper-printed", paperPrinted},
    {"paper-l015", paperL015},
    {"paper-converged", paperConverged},
    {"paper-l015-converged", paperL015Converged},
    {"paper-limited", paperLimited},
    {"paper-implicit", paperImplicit},
    {"paper-l015-implicit", paperL015Implicit},
};

const Preset* find(const std::string& name) {
  for (const Preset& p : kPresets)
    if (name == p.name) return &p;
  return nullptr;
}

// A models/ scenario file as read by `amsim run --scenario models/<file>`, with the URDF it
// names given inline (so a preset needs no file: the server reads none).
Json modelDocument(const ModelFile& m) {
  Json doc = Json::parse(m.scenario_json);
  doc["model"].erase("urdf");
  doc["model"]["urdf_text"] = m.urdf_text;
  return doc;
}

const ModelFile* findModel(const std::string& name) {
  for (const ModelFile& m : shippedModelScenarios())
    if (Json::parse(m.scenario_json).value("name", std::string()) == name) return &m;
  return nullptr;
}

}  // namespace

std::vector<std::string> presetNames() {
  std::vector<std::string> names;
  for (const Preset& p : kPresets) names.emplace_back(p.name);
  for (const ModelFile& m : shippedModelScenarios()) names.push_back(Json::parse(m.scenario_json).at("name"));
  return names;
}

bool isPreset(const std::string& name) { return find(name) != nullptr || findModel(name) != nullptr; }

sim::Scenario presetScenario(const std::string& name) {
  if (const Preset* p = find(name)) return p->make();
  if (const ModelFile* m = findModel(name)) return scenarioFromJson(modelDocument(*m));
  throw fieldError("preset", "unknown preset '" + name + "'", "unknown_preset");
}

std::string presetDescription(const std::string& name) { return presetScenario(name).description; }

}  // namespace amsim::io
