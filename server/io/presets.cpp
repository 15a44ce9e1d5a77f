// The built-in scenarios: the paper's (model.md's reading), its gains exactly as printed,
// and its geometry with 0.15 m links.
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
  g.a = Vec8::Constant(15.0);
  g.b = Vec8::Constant(5.0);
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

constexpr Preset kPresets[] = {
    {"paper", paper},
    {"paper-printed", paperPrinted},
    {"paper-l015", paperL015},
};

const Preset* find(const std::string& name) {
  for (const Preset& p : kPresets)
    if (name == p.name) return &p;
  return nullptr;
}

}  // namespace

std::vector<std::string> presetNames() {
  std::vector<std::string> names;
  for (const Preset& p : kPresets) names.emplace_back(p.name);
  return names;
}

bool isPreset(const std::string& name) { return find(name) != nullptr; }

sim::Scenario presetScenario(const std::string& name) {
  const Preset* p = find(name);
  if (!p) throw fieldError("preset", "unknown preset '" + name + "'", "unknown_preset");
  return p->make();
}

std::string presetDescription(const std::string& name) { return presetScenario(name).description; }

}  // namespace amsim::io
