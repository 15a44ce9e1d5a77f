// amsim run | compare | model | presets | schema: the engine from the command line.
#include "server/cli/run_commands.hpp"

#include "server/cli/progress.hpp"
#include "server/io/json_read.hpp"
#include "server/io/result_json.hpp"
#include "server/io/scenario_json.hpp"
#include "server/io/set_path.hpp"
#include "sim/convergence.hpp"
#include "sim/model.hpp"
#include "sim/runner.hpp"
#include "sim/tree_model.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <functional>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

namespace amsim::cli {

namespace {

using io::Json;

// Exit codes: 0 finished, 2 bad input (scenario, flags, files), 3 the run diverged.
constexpr int kExitBadInput = 2;
constexpr int kExitDiverged = 3;

[[noreturn]] void failInput(const std::string& command, const std::string& message) {
  std::cerr << "amsim " << command << ": " << message << "\n";
  throw CLI::RuntimeError(kExitBadInput);
}

struct ScenarioOptions {
  std::string scenario = "paper";
  std::string controller;
  double dt = 0.0;
  std::vector<std::string> sets;
};

void addScenarioOptions(CLI::App* cmd, ScenarioOptions& o, bool with_controller) {
  cmd->add_option("--scenario", o.scenario, "a preset (amsim presets lists them) or a scenario JSON file")
      ->capture_default_str();
  if (with_controller)
    cmd->add_option("--controller", o.controller, "override the controller: anftsmc, nftsmc or smc")
        ->check(CLI::IsMember({"anftsmc", "nftsmc", "smc"}));
  cmd->add_option("--dt", o.dt, "override the integration step dt [s]")->check(CLI::PositiveNumber);
  cmd->add_option("--set", o.sets, "override a scenario field: dotted.path=value (repeatable), e.g. duration=2, controller.gains.k=60")
      ->allow_extra_args(false);
}

// The scenario document: a preset name or a file, then the flags' overrides on top.
Json scenarioDocument(const std::string& command, const ScenarioOptions& o) {
  Json doc;
  if (io::isPreset(o.scenario)) {
    doc = {{"preset", o.scenario}};
  } else {
    std::ifstream in(o.scenario);
    if (!in) {
      std::string names;
      for (const auto& n : io::presetNames()) names += (names.empty() ? "" : ", ") + n;
      failInput(command, "--scenario '" + o.scenario + "' is neither a preset (" + names + ") nor a readable file");
    }
    doc = Json::parse(in, nullptr, false);
    if (doc.is_discarded()) failInput(command, "--scenario file '" + o.scenario + "' is not valid JSON");
    // The file's model.urdf is relative to the file; --set paths stay relative to here.
    io::resolveScenarioPaths(doc, std::filesystem::path(o.scenario).parent_path().string());
  }
  try {
    for (const std::string& set : o.sets) {
      const auto eq = set.find('=');
      if (eq == std::string::npos || eq == 0)
        failInput(command, "--set '" + set + "' must look like path=value (e.g. controller.gains.k=60)");
      io::setPath(doc, set.substr(0, eq), set.substr(eq + 1));
    }
    if (!o.controller.empty()) io::setPath(doc, "controller.type", "\"" + o.controller + "\"");
    if (o.dt > 0.0) doc["dt"] = o.dt;
  } catch (const Error& e) {
    failInput(command, e.what());
  }
  return doc;
}

sim::Scenario parseScenario(const std::string& command, const Json& doc) {
  try {
    return io::scenarioFromJson(doc, io::ScenarioReadOptions{.read_files = true});
  } catch (const Error& e) {
    failInput(command, std::string("invalid scenario: ") + e.what() +
                           (e.path().empty() ? "" : " [field " + e.path() + "]"));
  }
}

// A scenario for a command that runs the simulation (run, compare): any vehicle.
sim::Scenario parseRunnableScenario(const std::string& command, const Json& doc) { return parseScenario(command, doc); }

// The paper's Table 2 (RMS of the tracking errors), for side-by-side reports.
constexpr std::array<std::array<double, 3>, kDof> kPaperTable2 = {{
    {7.1487e-4, 0.0017, 0.0035},
    {0.9259, 0.9579, 0.9570},
    {4.6492, 5.7504, 5.7423},
    {3.0654e-5, 2.2060e-5, 5.9133e-5},
    {0.0935, 0.0956, 0.0957},
    {0.9259, 0.9580, 0.9570},
    {0.4667, 0.4788, 0.4787},
    {0.4662, 0.8306, 1.6344},
}};

constexpr std::array<const char*, 3> kCompareControllers = {"anftsmc", "nftsmc", "smc"};
constexpr std::array<const char*, 3> kCompareLabels = {"ANFTSMC+NDO", "NFTSMC", "SMC"};

std::string fmt(double v) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

std::string describe(const sim::Scenario& s) {
  std::ostringstream out;
  const bool observer = s.controller.observer.enabled;
  out << "scenario " << s.name << ": " << control::controllerName(s.controllerType())
      << (observer ? " with observer" : "")
      << (s.controller.discretization == control::Discretization::kImplicit ? ", implicit discretization" : "") << ", "
      << (s.integrator.type == sim::IntegratorType::kRk4 ? "RK4" : "Dormand-Prince") << " dt = " << s.dt
      << " s, duration " << s.duration << " s";
  return out.str();
}

std::string statusLine(const sim::RunResult& r, double wall_s) {
  std::ostringstream out;
  out << (r.status == sim::RunStatus::kFinished ? "finished" : "DIVERGED") << " at t = " << r.t_end << " s after "
      << r.steps << " steps (" << fmt(wall_s) << " s wall)";
  if (!r.message.empty()) out << ": " << r.message;
  return out.str();
}

void printRunSummary(const sim::Scenario& s, const sim::RunResult& r, double wall_s) {
  std::printf("%s\n%s\n\n", describe(s).c_str(), statusLine(r, wall_s).c_str());
  std::printf("%-6s %11s %11s %11s %12s %11s %15s\n", "coord", "rms", "max |e|", "final", "settling [s]",
              "peak |u|", "chattering [/s]");
  const std::vector<std::string> names = sim::coordinateNames(s);
  for (std::size_t i = 0; i < r.metrics.coordinates.size(); ++i) {
    const auto& c = r.metrics.coordinates[i];
    const auto& u = r.metrics.inputs[i];
    std::printf("%-6s %11s %11s %11s %12s %11s %15s\n", names[i].c_str(), fmt(c.rms).c_str(),
                fmt(c.max_abs).c_str(), fmt(c.final).c_str(), fmt(c.settling_time).c_str(),
                fmt(u.peak_abs).c_str(), fmt(u.chattering).c_str());
  }
}

struct TimedResult {
  sim::RunResult result;
  double wall_s = 0.0;
};

TimedResult timedRun(const sim::Scenario& s, const sim::RunCallbacks& callbacks) {
  const auto start = std::chrono::steady_clock::now();
  TimedResult out{sim::runScenario(s, callbacks), 0.0};
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

// ------------------------------------------------------------------- run

struct RunOptions {
  ScenarioOptions scenario;
  std::string out_csv;
  double out_hz = 0.0;  // CSV rows per simulated second; 0 = every step
  bool json = false;
  bool convergence = false;
};

sim::ConvergenceReport timedConvergence(const std::string& command, const sim::Scenario& s,
                                           const sim::ConvergenceCallbacks& callbacks, double& wall_s) {
  const auto start = std::chrono::steady_clock::now();
  try {
    sim::ConvergenceReport report = sim::checkConvergence(s, {}, callbacks);
    wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return report;
  } catch (const Error& e) {
    failInput(command, std::string("--convergence: ") + e.what() + (e.path().empty() ? "" : " [field " + e.path() + "]"));
  }
}

void runCommand(const RunOptions& o) {
  const Json doc = scenarioDocument("run", o.scenario);
  const sim::Scenario scenario = parseRunnableScenario("run", doc);
  if (!std::isfinite(scenario.duration)) failInput("run", "duration must be finite for a batch run");

  std::ofstream csv;
  std::string buffer;
  if (!o.out_csv.empty()) {
    csv.open(o.out_csv);
    if (!csv) failInput("run", "cannot write --out '" + o.out_csv + "'");
    csv << io::csvHeader(sim::coordinateNames(scenario), sim::linearCoordinates(scenario));
  }
  ProgressBar progress("run " + scenario.name, o.convergence ? 3 : 1);
  std::function<void(const sim::Sample&)> on_sample;
  if (csv.is_open()) {
    const std::uint64_t every =
        o.out_hz > 0.0 ? std::max<std::uint64_t>(1, std::llround(1.0 / (o.out_hz * scenario.dt))) : 1;
    on_sample = [&, every](const sim::Sample& s) {
      if (s.step % every != 0) return;
      io::appendCsvRow(buffer, s);
      if (buffer.size() > (1 << 20)) csv << buffer, buffer.clear();
    };
  }
  TimedResult r;
  std::optional<sim::ConvergenceReport> convergence;
  if (o.convergence) {
    sim::ConvergenceCallbacks callbacks;
    callbacks.on_progress = [&](int run, double f) { progress.update(run, f); };
    callbacks.on_dt_sample = on_sample;
    convergence = timedConvergence("run", scenario, callbacks, r.wall_s);
    r.result = convergence->runs[0];
  } else {
    sim::RunCallbacks callbacks;
    callbacks.on_progress = [&](double f) { progress.update(0, f); };
    callbacks.on_sample = on_sample;
    r = timedRun(scenario, callbacks);
  }
  progress.finish();
  if (csv.is_open()) {
    csv << buffer;
    csv.close();
    if (!csv) failInput("run", "writing --out '" + o.out_csv + "' failed");
  }

  if (o.json) {
    Json out = io::runResultToJson(r.result, sim::coordinateNames(scenario));
    out["scenario"] = scenario.name;
    out["controller"] = control::controllerName(scenario.controllerType());
    if (convergence) out["convergence"] = io::convergenceToJson(*convergence);
    std::cout << out.dump() << "\n";
  } else {
    printRunSummary(scenario, r.result, r.wall_s);
    if (convergence) std::printf("\n%s", sim::convergenceTable(*convergence).c_str());
  }
  if (r.result.status == sim::RunStatus::kDiverged) throw CLI::RuntimeError(kExitDiverged);
}

// ------------------------------------------------------------------- compare

struct CompareOptions {
  ScenarioOptions scenario;
  std::string out_report;
  bool json = false;
  bool convergence = false;
};

// An RMS cell of the compare table: the value, and when the convergence check found it not
// converged, " ± e" with Richardson's error estimate e, or " ± >=d" with the change d at
// dt/2 when the runs are not in the asymptotic range (no estimate) — the dashboard's marks.
std::string rmsCell(double value, const std::optional<sim::ConvergenceReport>& report, int coordinate) {
  std::string cell = fmt(value);
  if (!report) return cell;
  const sim::ConvergenceEntry& e = report->entries[0][coordinate];  // kConvergenceMetrics[0]: rms
  if (e.converged) return cell;
  if (std::isfinite(e.error_estimate)) return cell + " ± " + fmt(e.error_estimate);
  if (std::isfinite(e.relative_change)) return cell + " ± >=" + fmt(e.relative_change * std::abs(value));
  return cell + " ± ?";
}

std::string compareReport(const std::string& base_name, const std::array<sim::Scenario, 3>& scenarios,
                          const std::array<TimedResult, 3>& results, bool with_paper,
                          const std::array<std::optional<sim::ConvergenceReport>, 3>& convergence) {
  std::ostringstream md;
  md << "Scenario `" << base_name << "`: " << scenarios[0].description << "\n\n";
  for (int c = 0; c < 3; ++c)
    md << "- " << kCompareLabels[c] << ": " << describe(scenarios[c]) << "; " << statusLine(results[c].result, results[c].wall_s)
       << "\n";
  md << "\nRMS of the tracking errors (amsim";
  if (with_paper) md << ", and the paper's Table 2";
  md << "):\n\n| coordinate | ANFTSMC+NDO | NFTSMC | SMC |";
  if (with_paper) md << " paper ANFTSMC | paper NFTSMC | paper SMC |";
  md << "\n|---|---|---|---|" << (with_paper ? "---|---|---|" : "") << "\n";
  const std::vector<std::string> names = sim::coordinateNames(scenarios[0]);
  const std::vector<bool> linear = sim::linearCoordinates(scenarios[0]);
  const int n = static_cast<int>(names.size());
  for (int i = 0; i < n; ++i) {
    md << "| " << names[i] << " (" << (linear[i] ? "m" : "rad") << ") |";
    for (int c = 0; c < 3; ++c) md << " " << rmsCell(results[c].result.metrics.coordinates[i].rms, convergence[c], i) << " |";
    if (with_paper)
      for (int c = 0; c < 3; ++c) md << " " << fmt(kPaperTable2[i][c]) << " |";
    md << "\n";
  }
  if (convergence[0] || convergence[1] || convergence[2]) {
    md << "\nConvergence checked at dt, dt/2, dt/4 = " << fmt(scenarios[0].dt) << ", " << fmt(scenarios[0].dt / 2)
       << ", " << fmt(scenarios[0].dt / 4)
       << " s (beside each law: 6x its steps): a value with ± is not converged to "
       << fmt(100.0 * (convergence[0] ? convergence[0]->tolerance : 0.01))
       << "%; ± is the estimated discretization error (Richardson), or >= the change at dt/2 where the runs are not "
          "yet in the asymptotic range. Values without ± are converged.\n";
  } else {
    md << "\nNot checked for convergence (--convergence runs dt/2 and dt/4 beside each law).\n";
  }
  md << "\nChattering: total variation of u per second after t = " << scenarios[0].metrics.chattering_window_start
     << " s (N/s or N m/s), and peak |u|:\n\n| input | ANFTSMC+NDO | NFTSMC | SMC | peak ANFTSMC+NDO | peak NFTSMC | peak SMC |\n"
     << "|---|---|---|---|---|---|---|\n";
  for (int i = 0; i < n; ++i) {
    md << "| u_" << names[i] << " |";
    for (int c = 0; c < 3; ++c) md << " " << fmt(results[c].result.metrics.inputs[i].chattering) << " |";
    for (int c = 0; c < 3; ++c) md << " " << fmt(results[c].result.metrics.inputs[i].peak_abs) << " |";
    md << "\n";
  }
  return md.str();
}

void compareCommand(const CompareOptions& o) {
  std::array<sim::Scenario, 3> scenarios;
  for (int c = 0; c < 3; ++c) {
    ScenarioOptions so = o.scenario;
    so.controller = kCompareControllers[c];
    scenarios[c] = parseRunnableScenario("compare", scenarioDocument("compare", so));
    if (!std::isfinite(scenarios[c].duration)) failInput("compare", "duration must be finite for a batch run");
  }
  const Json base_doc = scenarioDocument("compare", o.scenario);
  const std::string preset = base_doc.value("preset", std::string("paper"));
  // The paper's Table 2 is for its vehicle.
  const bool with_paper = preset.rfind("paper", 0) == 0 && scenarios[0].closedForm();

  std::array<TimedResult, 3> results;
  std::array<std::optional<sim::ConvergenceReport>, 3> convergence;
  std::array<std::exception_ptr, 3> failures;
  ProgressBar progress("compare " + scenarios[0].name, o.convergence ? 9 : 3);
  {
    std::array<std::jthread, 3> workers;
    for (int c = 0; c < 3; ++c) {
      workers[c] = std::jthread([&, c] {
        if (o.convergence) {
          sim::ConvergenceCallbacks callbacks;
          callbacks.on_progress = [&, c](int run, double f) { progress.update(3 * c + run, f); };
          const auto start = std::chrono::steady_clock::now();
          try {
            convergence[c] = sim::checkConvergence(scenarios[c], {}, callbacks);
          } catch (...) {  // reported from the main thread, after every worker ended
            failures[c] = std::current_exception();
            return;
          }
          results[c].wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
          results[c].result = convergence[c]->runs[0];
          return;
        }
        sim::RunCallbacks callbacks;
        callbacks.on_progress = [&, c](double f) { progress.update(c, f); };
        results[c] = timedRun(scenarios[c], callbacks);
      });
    }
  }
  progress.finish();
  for (const std::exception_ptr& failure : failures) {
    if (!failure) continue;
    try {
      std::rethrow_exception(failure);
    } catch (const Error& e) {
      failInput("compare", std::string("--convergence: ") + e.what() + (e.path().empty() ? "" : " [field " + e.path() + "]"));
    }
  }

  const std::string report = compareReport(scenarios[0].name, scenarios, results, with_paper, convergence);
  if (!o.out_report.empty()) {
    std::ofstream out(o.out_report);
    out << report;
    if (!out) failInput("compare", "cannot write --out '" + o.out_report + "'");
  }
  if (o.json) {
    Json out = Json::object();
    for (int c = 0; c < 3; ++c) {
      Json r = io::runResultToJson(results[c].result, sim::coordinateNames(scenarios[c]));
      r["scenario"] = scenarios[c].name;
      r["controller"] = kCompareControllers[c];
      if (convergence[c]) r["convergence"] = io::convergenceToJson(*convergence[c]);
      out[kCompareControllers[c]] = std::move(r);
    }
    std::cout << out.dump() << "\n";
  } else {
    std::cout << report;
    for (int c = 0; c < 3; ++c)
      if (convergence[c]) std::cout << "\n" << kCompareLabels[c] << " " << sim::convergenceTable(*convergence[c]);
  }
}

// ------------------------------------------------------------------- model

struct ModelOptions {
  ScenarioOptions scenario;
  bool names = false;
};

// One line's xi or xi_dot: `coordinates` finite numbers.
void readCoordinates(const Json& in, const char* key, const std::string& expected, int coordinates, VecN& out) {
  if (!in.contains(key))
    throw fieldError(key, std::string(key) + ": missing (" + std::to_string(coordinates) + " numbers)", "missing_field");
  const Json& v = in[key];
  if (!v.is_array() || static_cast<int>(v.size()) != coordinates)
    throw fieldError(key,
                     std::string(key) + ": expected an array of " + std::to_string(coordinates) + " numbers (" + expected +
                         "), got " + (v.is_array() ? std::to_string(v.size()) : io::showValue(v)),
                     "invalid_type");
  out.resize(coordinates);
  for (int i = 0; i < coordinates; ++i) {
    const Json& e = v[i];
    if (!e.is_number() || !std::isfinite(e.get<double>()))
      throw fieldError(std::string(key) + "." + std::to_string(i),
                       std::string(key) + "." + std::to_string(i) + ": expected a finite number", "invalid_type");
    out[i] = e.get<double>();
  }
}

void modelCommand(const ModelOptions& o) {
  const sim::Scenario scenario = parseScenario("model", scenarioDocument("model", o.scenario));
  // A URDF vehicle: the tree model (any n); the paper parameters: the closed form.
  std::optional<sim::TreeModel> tree;
  std::optional<sim::Model> closed;
  std::vector<std::string> names;
  if (scenario.urdf) {
    tree.emplace(*scenario.urdf->tree);
    names = tree->coordinateNames();
  } else {
    closed.emplace(scenario.model);
    names.assign(kCoordinateNames.begin(), kCoordinateNames.end());
  }
  if (o.names) {
    std::cout << Json(names).dump() << "\n";
    return;
  }
  const int N = static_cast<int>(names.size());
  std::string expected;
  for (const std::string& name : names) expected += (expected.empty() ? "" : ", ") + name;
  VecN xi, xi_dot;
  sim::TreeDynamics d;
  std::string line;
  int line_number = 0;
  bool any_error = false;
  while (std::getline(std::cin, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    try {
      const Json in = Json::parse(line, nullptr, false);
      if (in.is_discarded()) throw fieldError("", "line is not valid JSON", "invalid_json");
      if (!in.is_object())
        throw fieldError("", "expected an object {\"xi\": [" + std::to_string(N) + "], \"xi_dot\": [" +
                                 std::to_string(N) + "]}",
                         "invalid_type");
      readCoordinates(in, "xi", expected, N, xi);
      readCoordinates(in, "xi_dot", expected, N, xi_dot);
      if (tree) {
        tree->evaluate(xi, xi_dot, d);
      } else {
        sim::Dynamics d8;
        closed->evaluate(VecN(xi), VecN(xi_dot), d8);
        d.M = d8.M, d.C_xidot = d8.C_xidot, d.G = d8.G;
      }
      Json M = Json::array();
      for (int r = 0; r < N; ++r) {
        Json row = Json::array();
        for (int c = 0; c < N; ++c) row.push_back(d.M(r, c));
        M.push_back(std::move(row));
      }
      Json C = Json::array(), G = Json::array();
      for (int i = 0; i < N; ++i) C.push_back(d.C_xidot[i]), G.push_back(d.G[i]);
      std::cout << Json{{"M", M}, {"C_xidot", C}, {"G", G}}.dump() << "\n";
    } catch (const Error& e) {
      any_error = true;
      std::cerr << "amsim model: line " << line_number << ": " << e.what() << "\n";
      std::cout << Json{{"error", {{"code", e.code()}, {"message", e.what()}, {"path", e.path()}, {"line", line_number}}}}.dump()
                << "\n";
    }
  }
  if (any_error) throw CLI::RuntimeError(kExitBadInput);
}

}  // namespace

void addRunCommands(CLI::App& app) {
  auto run_options = std::make_shared<RunOptions>();
  CLI::App* run = app.add_subcommand("run", "run one scenario and print its metrics");
  addScenarioOptions(run, run_options->scenario, true);
  run->add_option("--out", run_options->out_csv, "write every sample to this CSV file");
  run->add_option("--out-hz", run_options->out_hz, "with --out: rows per simulated second (default: every step)")
      ->check(CLI::PositiveNumber);
  run->add_flag("--json", run_options->json, "print one JSON object instead of the table");
  run->add_flag("--convergence", run_options->convergence,
                "also run at dt/2 and dt/4 (in parallel) and report each metric's discretization error");
  run->callback([run_options] { runCommand(*run_options); });

  auto compare_options = std::make_shared<CompareOptions>();
  CLI::App* compare = app.add_subcommand("compare", "run ANFTSMC+NDO, NFTSMC and SMC on one scenario, in parallel");
  addScenarioOptions(compare, compare_options->scenario, false);
  compare->add_option("--out", compare_options->out_report, "also write the report as Markdown to this file");
  compare->add_flag("--json", compare_options->json, "print one JSON object keyed by controller");
  compare->add_flag("--convergence", compare_options->convergence,
                    "also run each law at dt/2 and dt/4 (in parallel) and report each metric's discretization error");
  compare->callback([compare_options] { compareCommand(*compare_options); });

  auto model_options = std::make_shared<ModelOptions>();
  CLI::App* model = app.add_subcommand(
      "model",
      "read {\"xi\":[6+n],\"xi_dot\":[6+n]} lines on stdin, write {\"M\",\"C_xidot\",\"G\"} lines (true model; n = 2 "
      "for the paper parameters, the URDF's joints with model.urdf)");
  addScenarioOptions(model, model_options->scenario, false);
  model->add_flag("--names", model_options->names, "print the coordinate names (a JSON array) and exit");
  model->callback([model_options] { modelCommand(*model_options); });

  auto presets_json = std::make_shared<bool>(false);
  CLI::App* presets = app.add_subcommand("presets", "list the built-in scenarios");
  presets->add_flag("--json", *presets_json, "print each preset's complete scenario as JSON");
  presets->callback([presets_json] {
    if (*presets_json) {
      Json out = Json::object();
      for (const auto& name : io::presetNames()) out[name] = io::scenarioToJson(io::presetScenario(name));
      std::cout << out.dump(2) << "\n";
      return;
    }
    for (const auto& name : io::presetNames())
      std::cout << name << "\n    " << io::presetDescription(name) << "\n";
  });

  CLI::App* schema = app.add_subcommand("schema", "print the scenario JSON Schema");
  schema->callback([] { std::cout << io::scenarioSchema().dump(2) << "\n"; });
}

}  // namespace amsim::cli
