// The scenario JSON format: presets, overrides, canonical round trip, every kind of bad
// field rejected with its path, the schema in step with the code, and the CSV format.
#include "server/io/controller_catalog.hpp"
#include "server/io/result_json.hpp"
#include "server/io/scenario_json.hpp"
#include "server/io/set_path.hpp"
#include "sim/runner.hpp"
#include "sim/simulation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>

namespace amsim::io {
namespace {

TEST(ScenarioJson, EveryPresetRoundTripsThroughItsCanonicalForm) {
  for (const std::string& name : presetNames()) {
    const sim::Scenario s = presetScenario(name);
    const Json canonical = scenarioToJson(s);
    const sim::Scenario back = scenarioFromJson(canonical);
    EXPECT_EQ(scenarioToJson(back), canonical) << name;
    EXPECT_EQ(scenarioToJson(scenarioFromJson({{"preset", name}})), canonical) << name;
  }
}

TEST(ScenarioJson, PaperPresetIsTheModelDocumentsScenario) {
  const sim::Scenario s = scenarioFromJson({{"preset", "paper"}});
  EXPECT_EQ(s.controllerType(), control::ControllerType::kAnftsmc);
  const auto& g = std::get<control::AnftsmcGains>(s.controller.gains);
  EXPECT_EQ(g.a[0], 5.0);
  EXPECT_EQ(g.b[0], 15.0);
  EXPECT_EQ(s.model.links[1].length, 0.015);
  EXPECT_EQ(s.dt, 1e-4);
  EXPECT_EQ(s.duration, 10.0);
  EXPECT_TRUE(s.controller.observer.enabled);
  EXPECT_EQ(std::get<control::AnftsmcGains>(presetScenario("paper-printed").controller.gains).a[0], 15.0);
  EXPECT_EQ(presetScenario("paper-l015").model.links[0].length, 0.15);
}

TEST(ScenarioJson, ChangingTheControllerTypeStartsFromThatLawsDefaults) {
  const sim::Scenario s = scenarioFromJson(Json::parse(R"({"preset": "paper-printed", "controller": {"type": "smc"}})"));
  EXPECT_EQ(s.controllerType(), control::ControllerType::kSmc);
  EXPECT_EQ(std::get<control::SmcGains>(s.controller.gains).c[0], 10.0);
  EXPECT_FALSE(s.controller.observer.enabled);  // the paper's baselines have no observer
  const sim::Scenario t = scenarioFromJson(Json::parse(
      R"({"controller": {"type": "nftsmc", "gains": {"mu2": [1, 2, 3, 4, 5, 6, 7, 8]}, "observer": {"enabled": true}}})"));
  EXPECT_EQ(std::get<control::NftsmcGains>(t.controller.gains).mu2[7], 8.0);
  EXPECT_TRUE(t.controller.observer.enabled);
}

// The discretization defaults to the paper's explicit law, is read by name, survives a
// change of law (it is the sampling's, not the gains'), and the implicit presets set it.
TEST(ScenarioJson, DiscretizationIsReadKeptAcrossLawsAndSetByTheImplicitPresets) {
  EXPECT_EQ(scenarioFromJson({{"preset", "paper"}}).controller.discretization, control::Discretization::kExplicit);
  EXPECT_EQ(scenarioToJson(presetScenario("paper"))["controller"]["discretization"], "explicit");
  const sim::Scenario s = scenarioFromJson(Json::parse(R"({"controller": {"discretization": "implicit"}})"));
  EXPECT_EQ(s.controller.discretization, control::Discretization::kImplicit);
  EXPECT_EQ(scenarioToJson(s)["controller"]["discretization"], "implicit");
  for (const char* law : {"nftsmc", "smc", "anftsmc"}) {
    Json doc = {{"preset", "paper-implicit"}, {"controller", {{"type", law}}}};
    EXPECT_EQ(scenarioFromJson(doc).controller.discretization, control::Discretization::kImplicit) << law;
  }
  const sim::Scenario l015 = presetScenario("paper-l015-implicit");
  EXPECT_EQ(l015.controller.discretization, control::Discretization::kImplicit);
  EXPECT_EQ(l015.model.links[1].length, 0.15);
  EXPECT_EQ(l015.dt, 1e-4);
  EXPECT_EQ(presetScenario("paper-implicit").dt, 1e-4);
  EXPECT_EQ(scenarioFromJson(Json::parse(R"({"preset": "paper-implicit", "controller": {"discretization": "explicit"}})"))
                .controller.discretization,
            control::Discretization::kExplicit);
}

TEST(ScenarioJson, OverridesMergeOntoThePreset) {
  const sim::Scenario s = scenarioFromJson(Json::parse(R"({
      "duration": 2, "dt": 0.0002,
      "model": {"links": {"1": {"length": 0.15}}, "base": {"inertia": {"z": 3.0}}},
      "reference": {"z": 3, "x": {"amplitude": 2}, "q1": {"type": "step", "final": 1, "time": 0.5}},
      "initial": {"xi": {"q2": 0.1}},
      "controller": {"gains": {"k": 60, "alpha": {"q2": 30}}},
      "disturbance": [{"type": "gust", "amplitude": 0.5, "seed": 7}]})"));
  EXPECT_EQ(s.duration, 2.0);
  EXPECT_EQ(s.model.links[1].length, 0.15);
  EXPECT_EQ(s.model.links[0].length, 0.015);
  EXPECT_EQ(s.model.base_inertia.z(), 3.0);
  EXPECT_EQ(s.model.base_inertia.x(), 1.24);
  EXPECT_EQ(s.reference.terms[2].kind, sim::ReferenceTerm::Kind::kConstant);
  EXPECT_EQ(s.reference.terms[2].value, 3.0);
  EXPECT_EQ(s.reference.terms[0].amplitude, 2.0);
  EXPECT_GT(s.reference.terms[0].omega, 1.5);  // the rest of x's sinusoid stays
  EXPECT_EQ(s.reference.terms[6].kind, sim::ReferenceTerm::Kind::kStep);
  EXPECT_EQ(s.reference.terms[6].final_value, 1.0);
  EXPECT_EQ(s.xi0[7], 0.1);
  const auto& g = std::get<control::AnftsmcGains>(s.controller.gains);
  EXPECT_EQ(g.k[3], 60.0);
  EXPECT_EQ(g.alpha[7], 30.0);
  EXPECT_EQ(g.alpha[0], 20.0);
  ASSERT_EQ(s.disturbance.count, 1);
  EXPECT_EQ(s.disturbance.terms[0].kind, sim::DisturbanceTerm::Kind::kGust);
  EXPECT_EQ(s.disturbance.terms[0].seed, 7u);
}

TEST(ScenarioJson, NullDurationRunsUntilStopped) {
  const sim::Scenario s = scenarioFromJson(Json::parse(R"({"duration": null})"));
  EXPECT_FALSE(std::isfinite(s.duration));
  EXPECT_TRUE(scenarioToJson(s)["duration"].is_null());
}

TEST(ScenarioJson, SetPathBuildsOverridesFromDottedPaths) {
  Json doc = {{"preset", "paper"}};
  setPath(doc, "model.links.1.length", "0.15");
  setPath(doc, "controller.gains.k", "60");
  setPath(doc, "duration", "2");
  setPath(doc, "reference.z", "3");
  setPath(doc, "initial.xi.q2", "0.1");
  setPath(doc, "disturbance.0.amplitude", "[1, 1, 1, 1, 1, 1, 1, 2]");
  setPath(doc, "name", "my run");  // not JSON: taken as a string
  const sim::Scenario s = scenarioFromJson(doc);
  EXPECT_EQ(s.model.links[1].length, 0.15);
  EXPECT_EQ(std::get<control::AnftsmcGains>(s.controller.gains).k[0], 60.0);
  EXPECT_EQ(s.duration, 2.0);
  EXPECT_EQ(s.reference.terms[2].value, 3.0);
  EXPECT_EQ(s.xi0[7], 0.1);
  EXPECT_EQ(s.disturbance.terms[0].amplitude[7], 2.0);
  EXPECT_EQ(s.disturbance.terms[0].omega[0], 0.5);  // merged onto the preset's term
  EXPECT_EQ(s.name, "my run");

  Json file = Json::parse(R"({"disturbance": [{"type": "constant", "amplitude": 1}]})");
  setPath(file, "disturbance.0.amplitude", "3");  // into an existing array element
  EXPECT_EQ(scenarioFromJson(file).disturbance.terms[0].amplitude[0], 3.0);
}

TEST(ScenarioJson, SetPathTakesListIndicesInBrackets) {
  Json bracketed = {{"preset", "paper"}}, dotted = bracketed;
  setPath(bracketed, "initial.xi[2]", "1");
  setPath(bracketed, "disturbance[0].amplitude", "2");
  setPath(bracketed, "model.links[1].length", "0.15");
  setPath(dotted, "initial.xi.2", "1");
  setPath(dotted, "disturbance.0.amplitude", "2");
  setPath(dotted, "model.links.1.length", "0.15");
  EXPECT_EQ(bracketed, dotted);
  EXPECT_EQ(scenarioFromJson(bracketed).xi0[2], 1.0);
  EXPECT_EQ(splitSetPath("a[1][2].b"), (std::vector<std::string>{"a", "1", "2", "b"}));

  for (const char* bad : {"", "a..b", "a[", "a[x]", "[0]", "a[1]b", "a.", "a[1]."}) {
    Json doc = Json::object();
    EXPECT_THROW(setPath(doc, bad, "1"), Error) << bad;
  }
  // Into a list the document holds, the index must exist.
  Json file = Json::parse(R"({"disturbance": [{"type": "constant", "amplitude": 1}]})");
  try {
    setPath(file, "disturbance[1].amplitude", "3");
    FAIL() << "an index past the document's list was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.path(), "disturbance.1");
    EXPECT_EQ(e.code(), "out_of_range");
  }
}

struct BadField {
  const char* document;
  const char* path;
  const char* code;
  const char* message_part;
};

class ScenarioJsonRejects : public ::testing::TestWithParam<BadField> {};

TEST_P(ScenarioJsonRejects, NamingThePathAndTheProblem) {
  const BadField& bad = GetParam();
  try {
    scenarioFromJson(Json::parse(bad.document));
    FAIL() << "accepted " << bad.document;
  } catch (const Error& e) {
    EXPECT_EQ(e.path(), bad.path) << e.what();
    EXPECT_EQ(e.code(), bad.code) << e.what();
    EXPECT_NE(std::string(e.what()).find(bad.message_part), std::string::npos) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Table, ScenarioJsonRejects,
    ::testing::Values(
        BadField{R"([1, 2])", "", "invalid_type", "expected an object"},
        BadField{R"({"preset": "papr"})", "preset", "unknown_preset", "paper, paper-printed, paper-l015, paper-converged"},
        BadField{R"({"preset": 3})", "preset", "invalid_type", "expected a string"},
        BadField{R"({"controler": {}})", "controler", "unknown_field", "did you mean 'controller'"},
        BadField{R"({"dt": -1})", "dt", "out_of_range", "> 0"},
        BadField{R"({"dt": "fast"})", "dt", "invalid_type", "expected a number"},
        BadField{R"({"dt": true})", "dt", "invalid_type", "expected a number"},
        BadField{R"({"duration": 0})", "duration", "out_of_range", "duration"},
        // Step counts that do not fit (a double too large for the counter it becomes).
        BadField{R"({"duration": 1e308})", "duration", "out_of_range", "steps can be run"},
        BadField{R"({"duration": 1e12, "dt": 1e-5})", "duration", "out_of_range", "steps can be run"},
        BadField{R"({"controller": {"sample_period": 1e300}})", "controller.sample_period", "out_of_range", "steps of dt"},
        BadField{R"({"controller": {"type": "pid"}})", "controller.type", "unknown_controller", "anftsmc, nftsmc, smc or external"},
        BadField{R"({"controller": {"gains": {"k": -5}}})", "controller.gains.k", "out_of_range", "> 0"},
        BadField{R"({"controller": {"gains": {"kk": 5}}})", "controller.gains.kk", "unknown_field", "did you mean 'k'"},
        BadField{R"({"controller": {"gains": {"alpha": [1, 2]}}})", "controller.gains.alpha", "invalid_length", "8 numbers"},
        BadField{R"({"controller": {"gains": {"alpha": {"q3": 1}}}})", "controller.gains.alpha.q3", "unknown_field", "coordinate"},
        BadField{R"({"controller": {"type": "nftsmc", "gains": {"p": 7}}})", "controller.gains.p", "out_of_range", "1 < p/q < 2"},
        BadField{R"({"controller": {"type": "smc", "gains": {"a": 1}}})", "controller.gains.a", "unknown_field", "c, kappa, eps"},
        BadField{R"({"controller": {"sample_period": 0.00015}})", "controller.sample_period", "out_of_range", "whole multiple of dt"},
        BadField{R"({"controller": {"discretization": "midpoint"}})", "controller.discretization", "invalid_value",
                 "\"explicit\", \"implicit\""},
        BadField{R"({"controller": {"discretization": true}})", "controller.discretization", "invalid_type", "expected a string"},
        BadField{R"({"controller": {"observer": {"bandwidth": 0}}})", "controller.observer.bandwidth", "out_of_range", "> 0"},
        BadField{R"({"controller": {"observer": {"enabled": "yes"}}})", "controller.observer.enabled", "invalid_type", "true or false"},
        BadField{R"({"integrator": {"type": "euler"}})", "integrator.type", "invalid_value", "rk4 or dopri5"},
        BadField{R"({"integrator": {"type": "dopri5", "rtol": 0}})", "integrator.rtol", "out_of_range", "> 0"},
        BadField{R"({"model": {"links": [{"length": -1}, {}]}})", "model.links.0.length", "out_of_range", ">= 0"},
        BadField{R"({"model": {"base": {"mass": 0}}})", "model.base.mass", "out_of_range", "> 0"},
        BadField{R"({"model": {"joint_axes": [[0, 0, 0], [0, 1, 0]]}})", "model.joint_axes.0", "out_of_range", "non-zero"},
        BadField{R"({"model": {"links": [{}]}})", "model.links", "invalid_length", "2 elements"},
        BadField{R"({"model": {"base": {"inertia": [1, 1]}}})", "model.base.inertia", "invalid_length", "3 numbers"},
        BadField{R"({"uncertainty": {"M_scale": 0}})", "uncertainty.M_scale", "out_of_range", "> 0"},
        BadField{R"({"initial": {"xi": [1, 2, 3]}})", "initial.xi", "invalid_length", "8 numbers"},
        BadField{R"({"initial": {"xi": [0, 0, 0, 0, 0, 0, 0, null]}})", "initial.xi.7", "invalid_type", "expected a number"},
        BadField{R"({"reference": {"w": 1}})", "reference.w", "unknown_field", "expected x, y, z"},
        BadField{R"({"reference": {"x": {"type": "ramp"}}})", "reference.x.type", "invalid_value", "smooth_step"},
        BadField{R"({"reference": {"x": {"amplitud": 1}}})", "reference.x.amplitud", "unknown_field", "did you mean 'amplitude'"},
        BadField{R"({"reference": {"x": {"type": "smooth_step", "duration": 0}}})", "reference.x.duration", "out_of_range", "> 0"},
        BadField{R"({"disturbance": [{"type": "sinusoid", "omega": "x"}]})", "disturbance.0.omega", "invalid_type", "expected a number"},
        BadField{R"({"disturbance": [{"type": "wind"}]})", "disturbance.0.type", "invalid_value", "sinusoid, constant, step or gust"},
        BadField{R"({"disturbance": [{"type": "step", "start": 2, "end": 1}]})", "disturbance.0.end", "out_of_range", "before start"},
        BadField{R"({"disturbance": [{"type": "gust", "seed": -1}]})", "disturbance.0.seed", "out_of_range", ">= 0"},
        BadField{R"({"disturbance": {"5": {}}})", "disturbance.5", "unknown_field", "term index"},
        BadField{R"({"disturbance": 1})", "disturbance", "invalid_type", "array of disturbance terms"},
        BadField{R"({"metrics": {"settling_tolerance": -1}})", "metrics.settling_tolerance", "out_of_range", "> 0"},
        BadField{R"({"divergence": {"max_abs_state": 0}})", "divergence.max_abs_state", "out_of_range", "> 0"},
        BadField{R"({"actuators": {"limit": 5}})", "actuators.limit", "unknown_field", "did you mean 'limits'"},
        BadField{R"({"actuators": []})", "actuators", "invalid_type", "expected an object"},
        BadField{R"({"actuators": {"limits": -5}})", "actuators.limits.x", "out_of_range", "> 0"},
        BadField{R"({"actuators": {"limits": [1, 2]}})", "actuators.limits", "invalid_length", "8 values"},
        BadField{R"({"actuators": {"limits": "big"}})", "actuators.limits", "invalid_type", "expected null, a number"},
        BadField{R"({"actuators": {"rate_limits": {"q3": 1}}})", "actuators.rate_limits.q3", "unknown_field", "unknown input"},
        BadField{R"({"actuators": {"rate_limits": [1, 1, 1, 1, 1, 1, 1, 0]}})", "actuators.rate_limits.q2", "out_of_range", "> 0"},
        BadField{R"({"actuators": {"time_constants": {"q2": -0.1}}})", "actuators.time_constants.q2", "out_of_range", ">= 0"},
        BadField{R"({"actuators": {"time_constants": [0, 0, 0, 0, 0, 0, 0, "x"]}})", "actuators.time_constants.7", "invalid_type", "expected a number"}));

TEST(ScenarioJson, ActuatorsReadNullAsNoneAndRoundTrip) {
  const sim::Scenario none = scenarioFromJson({{"preset", "paper"}});
  EXPECT_FALSE(none.actuators.active());
  EXPECT_EQ(scenarioToJson(none)["actuators"], Json::parse(R"({"limits": null, "rate_limits": null, "time_constants": null})"));

  const sim::Scenario s = scenarioFromJson(Json::parse(
      R"({"actuators": {"limits": [40, 40, 60, 2, 2, 1, null, 0.5], "rate_limits": 1000, "time_constants": {"q2": 0.02}}})"));
  EXPECT_EQ(s.actuators.limits[0], 40.0);
  EXPECT_TRUE(std::isinf(s.actuators.limits[6]));
  EXPECT_EQ(s.actuators.limits[7], 0.5);
  EXPECT_EQ(s.actuators.rate_limits[3], 1000.0);
  EXPECT_EQ(s.actuators.time_constants[7], 0.02);
  EXPECT_EQ(s.actuators.time_constants[0], 0.0);
  const Json j = scenarioToJson(s)["actuators"];
  EXPECT_EQ(j["limits"], Json::parse("[40, 40, 60, 2, 2, 1, null, 0.5]"));
  EXPECT_EQ(j["rate_limits"], 1000.0);
  EXPECT_EQ(j["time_constants"], Json::parse("[null, null, null, null, null, null, null, 0.02]"));
  const sim::Scenario back = scenarioFromJson(scenarioToJson(s));
  EXPECT_EQ(scenarioToJson(back), scenarioToJson(s));

  Json doc = {{"preset", "paper"}};
  setPath(doc, "actuators.limits.z", "60");
  setPath(doc, "actuators.limits.x", "null");
  const sim::Scenario patched = scenarioFromJson(doc);
  EXPECT_EQ(patched.actuators.limits[2], 60.0);
  EXPECT_TRUE(std::isinf(patched.actuators.limits[0]));
}

TEST(GainsJson, PatchesValidateWithTheLawsRulesAndKeepTheBase) {
  const control::ControllerGains base = control::defaultGains(control::ControllerType::kAnftsmc);
  const control::ControllerGains patched = gainsFromJson(base, Json::parse(R"({"k": 70, "L1": 0.5})"), "gains");
  EXPECT_EQ(std::get<control::AnftsmcGains>(patched).k[0], 70.0);
  EXPECT_EQ(std::get<control::AnftsmcGains>(patched).L1, 0.5);
  EXPECT_EQ(std::get<control::AnftsmcGains>(patched).alpha[0], 20.0);
  EXPECT_EQ(gainsToJson(gainsFromJson(base, gainsToJson(base), "gains")), gainsToJson(base));
  try {
    gainsFromJson(base, Json::parse(R"({"L2": -1})"), "gains");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.path(), "gains.L2");
  }
}

TEST(ControllersJson, ListsEveryGainWithSymbolAndDefault) {
  const Json c = controllersJson();
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c[0]["type"], "anftsmc");
  EXPECT_EQ(c[0]["gains"].size(), 9u);
  EXPECT_EQ(c[0]["gains"][0]["symbol"], "α");
  EXPECT_EQ(c[0]["gains"][0]["default"], 20.0);
  EXPECT_EQ(c[1]["gains"].size(), 8u);
  EXPECT_EQ(c[2]["gains"].size(), 3u);
  // The external law: no gains, its settings with the defaults the parser applies.
  EXPECT_EQ(c[3]["type"], "external");
  EXPECT_TRUE(c[3]["gains"].empty());
  const sim::Scenario external =
      scenarioFromJson(Json{{"preset", "paper"}, {"controller", {{"type", "external"}}}});
  const Json settings = scenarioToJson(external)["controller"]["external"];
  for (const char* key : {"transport", "sync", "timeout", "on_timeout"})
    EXPECT_EQ(c[3]["external"][key]["default"], settings[key]) << key;
}

// Every field the canonical form writes is described by the schema, and the schema
// forbids fields the parser would reject.
// Where other names are allowed (the reference's terms keyed by a vehicle's joint names),
// additionalProperties is the schema each of them must meet.
void expectDescribed(const Json& value, const Json& schema, const std::string& path) {
  if (!value.is_object() || !schema.contains("properties")) return;
  const Json extra = schema.value("additionalProperties", Json(true));
  EXPECT_TRUE(extra == Json(false) || extra.is_object()) << path;
  for (const auto& [key, v] : value.items()) {
    if (schema["properties"].contains(key)) {
      expectDescribed(v, schema["properties"][key], path + "." + key);
      continue;
    }
    ASSERT_TRUE(extra.is_object()) << "schema lacks " << path << "." << key;
    expectDescribed(v, extra, path + "." + key);
  }
}

TEST(ScenarioSchema, DescribesEveryFieldOfTheCanonicalForm) {
  const Json& schema = scenarioSchema();
  EXPECT_EQ(schema["$schema"], "https://json-schema.org/draft/2020-12/schema");
  for (const std::string& name : presetNames()) expectDescribed(scenarioToJson(presetScenario(name)), schema, "");
  EXPECT_EQ(schema["properties"]["preset"]["enum"].size(), presetNames().size());
}

TEST(ResultJson, RunResultHasTheFieldsOfRunJson) {
  sim::Scenario s = presetScenario("paper");
  s.duration = 0.01;
  const Json r = runResultToJson(sim::runScenario(s));
  EXPECT_EQ(r["status"], "finished");
  EXPECT_EQ(r["steps"], 100);
  for (const char* key :
       {"rms", "max_abs", "final", "chattering", "peak_u", "settling_time", "integral_u_sq", "saturated_fraction"}) {
    ASSERT_TRUE(r.contains(key)) << key;
    EXPECT_EQ(r[key].size(), 8u) << key;
    EXPECT_TRUE(r[key].contains("q2")) << key;
  }
  EXPECT_TRUE(r["chattering"]["x"].is_null());  // the run ends before the 1 s window opens
}

TEST(SampleCsv, HeaderNamesEveryColumnWithItsUnitAndRowsRoundTripExactly) {
  const std::string header = csvHeader();
  auto count = [](const std::string& line) { return std::count(line.begin(), line.end(), ',') + 1; };
  EXPECT_EQ(count(header), 2 + 8 * 8 + 3);
  EXPECT_NE(header.find("t [s]"), std::string::npos);
  EXPECT_NE(header.find("u_q2 [N m]"), std::string::npos);
  EXPECT_NE(header.find("x_dot [m/s]"), std::string::npos);

  sim::Scenario s = presetScenario("paper");
  s.duration = 0.002;
  std::vector<sim::Sample> samples;
  sim::RunCallbacks callbacks;
  callbacks.on_sample = [&](const sim::Sample& sample) { samples.push_back(sample); };
  sim::runScenario(s, callbacks);
  for (const sim::Sample& sample : samples) {
    std::string row;
    appendCsvRow(row, sample);
    EXPECT_EQ(count(row), count(header));
    std::istringstream in(row);
    std::string cell;
    std::vector<double> values;
    while (std::getline(in, cell, ',')) values.push_back(std::strtod(cell.c_str(), nullptr));
    EXPECT_EQ(values[0], sample.t);
    for (int i = 0; i < kDof; ++i) {
      EXPECT_EQ(values[2 + i], sample.xi[i]);
      EXPECT_EQ(values[2 + 4 * kDof + i], sample.u[i]);
    }
    EXPECT_EQ(values.back(), sample.c_hat[2]);
  }
}

TEST(ScenarioJson, AnExternalControllerReadsItsSettingsAndRoundTrips) {
  const sim::Scenario s = scenarioFromJson(Json::parse(R"({"controller": {"type": "external",
      "external": {"sync": "latest", "timeout": 0.5, "on_timeout": "hold"}}})"));
  ASSERT_TRUE(s.externalControl());
  EXPECT_EQ(s.controllerName(), "external");
  EXPECT_EQ(s.controller.external->transport, sim::ControlTransport::kWebSocket);
  EXPECT_EQ(s.controller.external->sync, sim::ControlSync::kLatest);
  EXPECT_EQ(s.controller.external->timeout, 0.5);
  EXPECT_EQ(s.controller.external->on_timeout, sim::ControlTimeoutAction::kHold);
  EXPECT_FALSE(s.controller.observer.enabled);  // off by default for an external law
  const Json canonical = scenarioToJson(s);
  EXPECT_EQ(canonical["controller"]["type"], "external");
  EXPECT_FALSE(canonical["controller"].contains("gains"));
  EXPECT_EQ(scenarioToJson(scenarioFromJson(canonical)), canonical);
}

TEST(ScenarioJson, ExternalControllerMistakesNameTheField) {
  struct Case {
    const char* doc;
    const char* path;
  };
  for (const Case& c : {Case{R"({"controller": {"type": "external", "external": {"sync": "sometimes"}}})", "controller.external.sync"},
                        Case{R"({"controller": {"type": "external", "external": {"transport": "udp"}}})", "controller.external.transport"},
                        Case{R"({"controller": {"type": "external", "external": {"timeout": 0}}})", "controller.external.timeout"},
                        Case{R"({"controller": {"type": "external", "gains": {"k": 1}}})", "controller.gains"},
                        Case{R"({"controller": {"type": "smc", "external": {}}})", "controller.external"}}) {
    try {
      scenarioFromJson(Json::parse(c.doc));
      ADD_FAILURE() << c.doc << " was accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.path(), c.path) << c.doc << ": " << e.what();
    }
  }
}


// ---------------------------------------------------------------- model.urdf, model.urdf_text

std::string modelFile(const std::string& name) { return std::string(AMSIM_MODELS_DIR) + "/" + name; }

std::string fileText(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

const ScenarioReadOptions kReadFiles{.read_files = true};

void expectSameParams(const sim::ModelParams& a, const sim::ModelParams& b) {
  EXPECT_EQ(a.gravity, b.gravity);
  EXPECT_EQ(a.base_mass, b.base_mass);
  EXPECT_EQ(a.base_inertia, b.base_inertia);
  EXPECT_EQ(a.mount_offset, b.mount_offset);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(a.joint_axes[i], b.joint_axes[i]) << i;
    EXPECT_EQ(a.links[i].mass, b.links[i].mass) << i;
    EXPECT_EQ(a.links[i].length, b.links[i].length) << i;
    EXPECT_EQ(a.links[i].inertia, b.links[i].inertia) << i;
    EXPECT_EQ(a.links[i].com_fraction, b.links[i].com_fraction) << i;
  }
}

TEST(ScenarioUrdf, ThePaperUrdfGivesExactlyThePaperParametersAndRunsAsThePreset) {
  const sim::Scenario s = scenarioFromJson({{"model", {{"urdf", modelFile("paper.urdf")}}}}, kReadFiles);
  ASSERT_TRUE(s.urdf);
  EXPECT_TRUE(s.urdf->closed_form);
  EXPECT_EQ(s.urdf->path, modelFile("paper.urdf"));
  EXPECT_EQ(s.urdf->armCoordinates(), 2);
  expectSameParams(s.model, sim::ModelParams{});
  EXPECT_TRUE(s.closedForm());

  sim::Scenario a = presetScenario("paper"), b = s;
  a.duration = b.duration = 0.05;
  std::vector<sim::Sample> sa, sb;
  sim::RunCallbacks ca, cb;
  ca.on_sample = [&](const sim::Sample& x) { sa.push_back(x); };
  cb.on_sample = [&](const sim::Sample& x) { sb.push_back(x); };
  sim::runScenario(a, ca);
  sim::runScenario(b, cb);
  ASSERT_EQ(sa.size(), sb.size());
  for (std::size_t k = 0; k < sa.size(); ++k) {
    ASSERT_EQ(sa[k].xi, sb[k].xi) << k;
    ASSERT_EQ(sa[k].u, sb[k].u) << k;
  }
}

TEST(ScenarioUrdf, InlineTextRoundTripsAndKeepsTheTree) {
  const std::string text = fileText(modelFile("dual_arm.urdf"));
  const sim::Scenario s = scenarioFromJson({{"model", {{"urdf_text", text}, {"gravity", 9.5}}}});
  ASSERT_TRUE(s.urdf);
  EXPECT_FALSE(s.urdf->closed_form);
  EXPECT_EQ(s.urdf->armCoordinates(), 4);
  EXPECT_EQ(s.urdf->tree->gravity, 9.5);
  EXPECT_EQ(s.model.gravity, 9.5);
  const Json canonical = scenarioToJson(s);
  EXPECT_EQ(canonical["model"], Json({{"gravity", 9.5}, {"urdf_text", text}}));
  EXPECT_EQ(scenarioToJson(scenarioFromJson(canonical)), canonical);

  const sim::Scenario f = scenarioFromJson({{"model", {{"urdf", modelFile("arm3_pyp.urdf")}}}}, kReadFiles);
  const Json file_canonical = scenarioToJson(f);
  EXPECT_EQ(file_canonical["model"], Json({{"gravity", 9.81}, {"urdf", modelFile("arm3_pyp.urdf")}}));
  EXPECT_EQ(scenarioToJson(scenarioFromJson(file_canonical, kReadFiles)), file_canonical);
}

TEST(ScenarioUrdf, ScenarioFilePathsResolveAgainstTheFilesDirectory) {
  Json doc = {{"model", {{"urdf", "arm3_pyp.urdf"}}}};
  resolveScenarioPaths(doc, AMSIM_MODELS_DIR);
  EXPECT_EQ(doc["model"]["urdf"], modelFile("arm3_pyp.urdf"));
  Json absolute = {{"model", {{"urdf", "/abs/x.urdf"}}}};
  resolveScenarioPaths(absolute, "elsewhere");
  EXPECT_EQ(absolute["model"]["urdf"], "/abs/x.urdf");
  Json plain = {{"model", {{"gravity", 9}}}};
  resolveScenarioPaths(plain, "elsewhere");
  EXPECT_EQ(plain, Json({{"model", {{"gravity", 9}}}}));
}

TEST(ScenarioUrdf, MistakesNameTheField) {
  const std::string zero_mass =
      "<robot name='r'><link name='base'><inertial><mass value='1'/>"
      "<inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' izz='1'/></inertial></link>"
      "<joint name='j' type='continuous'><parent link='base'/><child link='arm'/></joint>"
      "<link name='arm'><inertial><mass value='0'/>"
      "<inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' izz='1'/></inertial></link></robot>";
  struct Case {
    Json model;
    std::string path, message;
    bool read_files = true;
  };
  for (const Case& c : {
           Case{{{"urdf", modelFile("paper.urdf")}, {"links", {{"0", {{"mass", 1}}}}}}, "model.links",
                "model.links: cannot be combined with model.urdf"},
           Case{{{"urdf_text", zero_mass}, {"mount_offset", {0, 0, 0}}}, "model.mount_offset", "cannot be combined"},
           Case{{{"urdf", modelFile("paper.urdf")}, {"urdf_text", zero_mass}}, "model.urdf_text", "not both"},
           Case{{{"urdf", 3}}, "model.urdf", "expected a string"},
           Case{{{"urdf", ""}}, "model.urdf", "empty"},
           Case{{{"urdf", modelFile("paper.urdf")}}, "model.urdf", "model.urdf_text", false},
           Case{{{"urdf", modelFile("no_such.urdf")}}, "model.urdf", "no_such.urdf"},
           Case{{{"urdf_text", zero_mass}}, "model.urdf_text", "has zero mass"},
           Case{{{"urdf_text", "<robot"}}, "model.urdf_text", "not well-formed XML"},
       }) {
    try {
      scenarioFromJson({{"model", c.model}}, ScenarioReadOptions{.read_files = c.read_files});
      ADD_FAILURE() << c.model.dump() << " was accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.path(), c.path) << c.model.dump() << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find(c.message), std::string::npos) << e.what();
      EXPECT_EQ(std::string(e.what()).find(c.path + ": " + c.path), std::string::npos) << e.what();
    }
  }
}

TEST(ScenarioUrdf, ATreeVehicleRunsInTheSimulation) {
  const sim::Scenario s = scenarioFromJson({{"model", {{"urdf", modelFile("arm3_pyp.urdf")}}}}, kReadFiles);
  ASSERT_TRUE(s.urdf);
  EXPECT_FALSE(s.urdf->closed_form);
  EXPECT_FALSE(s.closedForm());
  EXPECT_EQ(s.urdf->armCoordinates(), 3);
  EXPECT_EQ(s.coordinates(), 9);
  // The preset's per-coordinate settings took the vehicle's 9 coordinates.
  EXPECT_EQ(s.xi0.size(), 9);
  EXPECT_EQ(s.reference.count, 9);
  EXPECT_EQ(s.disturbance.coordinates, 9);
  EXPECT_EQ(control::gainCoordinates(s.controller.gains), 9);
  sim::Simulation sim(s);
  EXPECT_EQ(sim.coordinates(), 9);
  EXPECT_EQ(sim.coordinateNames(),
            (std::vector<std::string>{"x", "y", "z", "phi", "theta", "psi", "shoulder_pitch", "wrist_yaw", "wrist_pitch"}));
  EXPECT_EQ(sim.sample().xi.size(), 9);
  EXPECT_EQ(sim.sample().u.size(), 9);
  sim::Scenario short_run = s;
  short_run.duration = 0.01;
  const sim::RunResult r = sim::runScenario(short_run);
  EXPECT_EQ(r.status, sim::RunStatus::kFinished) << r.message;
  EXPECT_EQ(r.metrics.coordinates.size(), 9u);
}

TEST(ScenarioUrdf, PerCoordinateFieldsTakeTheVehiclesCountAndJointNames) {
  const Json doc = {{"model", {{"urdf", modelFile("arm3_pyp.urdf")}}},
                    {"initial", {{"xi", {{"wrist_yaw", 0.25}, {"q1", 0.1}}}}},
                    {"reference", {{"wrist_pitch", {{"type", "constant"}, {"value", -0.3}}}}},
                    {"controller", {{"gains", {{"k", {1, 2, 3, 4, 5, 6, 7, 8, 9}}}}}},
                    {"actuators", {{"limits", {{"shoulder_pitch", 2.0}}}}}};
  const sim::Scenario s = scenarioFromJson(doc, kReadFiles);
  EXPECT_EQ(s.xi0[6], 0.1);   // q1 is the first arm coordinate, shoulder_pitch
  EXPECT_EQ(s.xi0[7], 0.25);  // wrist_yaw by name
  EXPECT_EQ(s.reference.terms[8].value, -0.3);
  EXPECT_EQ(std::get<control::Anftsmc::Gains>(s.controller.gains).k[8], 9.0);
  EXPECT_EQ(s.actuators.limits[6], 2.0);
  EXPECT_TRUE(std::isinf(s.actuators.limits[8]));
  // The written scenario names the joints and reads back to the same values.
  const Json written = scenarioToJson(s);
  EXPECT_TRUE(written["reference"].contains("wrist_pitch"));
  EXPECT_EQ(written["initial"]["xi"].size(), 9u);

  auto errorOf = [&](const Json& patch) {
    Json d = doc;
    d.merge_patch(patch);
    try {
      scenarioFromJson(d, kReadFiles);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(errorOf({{"initial", {{"xi", {0, 0, 0, 0, 0, 0, 0, 0}}}}}),
            "initial.xi: expected 9 numbers (x, y, z, phi, theta, psi, shoulder_pitch, wrist_yaw, wrist_pitch), got an "
            "array of 8");
  EXPECT_EQ(errorOf({{"reference", {{"elbow", {{"type", "constant"}, {"value", 1}}}}}}).substr(0, 48),
            "reference.elbow: unknown coordinate 'elbow'; exp");
}

}  // namespace
}  // namespace amsim::io
