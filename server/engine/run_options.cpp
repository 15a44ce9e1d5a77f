#include "server/engine/run_options.hpp"

#include "server/io/json_text.hpp"
#include "sim/core/error.hpp"
#include "server/engine/command_log.hpp"
#include "sim/convergence.hpp"
#include "server/engine/stream_rate.hpp"
#include "server/io/scenario_json.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>
#include <string>

namespace amsim::engine {

using nlohmann::json;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double readNumber(const json& body, const char* key, double fallback, double min_exclusive,
                  double max_inclusive, bool allow_zero = false) {
  if (!body.contains(key)) return fallback;
  const json& v = body.at(key);
  if (!v.is_number())
    throw Error(ErrorKind::kInvalidInput, "invalid_type", std::string(key) + " must be a number, got " + io::toText(v), key);
  const double x = v.get<double>();
  if (!std::isfinite(x))
    throw Error(ErrorKind::kInvalidInput, "out_of_range", std::string(key) + " must be finite", key);
  const bool ok = (allow_zero && x == 0.0) || (x > min_exclusive && x <= max_inclusive);
  if (!ok)
    throw Error(ErrorKind::kInvalidInput, "out_of_range",
                   std::string(key) + " must be " + (allow_zero ? "0 or " : "") + "in (" +
                       std::to_string(min_exclusive) + ", " + std::to_string(max_inclusive) +
                       "], got " + io::toText(v),
                   key);
  return x;
}

// Fills o.replay (and o.stop_step for a logged stop) from command log entries.
void parseReplay(const json& entries, const sim::Scenario& scenario, RunOptions& o) {
  if (!entries.is_array())
    throw Error(ErrorKind::kInvalidInput, "invalid_type", "replay must be an array of command log entries", "replay");
  std::vector<ScheduledChange> out;
  control::ControllerGains gains = scenario.controller.gains;
  const std::vector<std::string> names = sim::coordinateNames(scenario);
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const std::string path = "replay." + std::to_string(i);
    const json& e = entries[i];
    if (!e.is_object()) throw Error(ErrorKind::kInvalidInput, "invalid_type", path + " must be an object", path);
    if (!e.contains("kind") || !e["kind"].is_string())
      throw Error(ErrorKind::kInvalidInput, "invalid_type", path + ".kind must be a string (gains, disturbance, pause, resume, stop)", path + ".kind");
    const std::string name = e["kind"].get<std::string>();
    const std::optional<CommandKind> kind = commandKindFromName(name);
    if (!kind)
      throw Error(ErrorKind::kInvalidInput, "invalid_value", path + ".kind must be gains, disturbance, pause, resume or stop, got \"" + name + "\"", path + ".kind");
    if (*kind == CommandKind::kPause || *kind == CommandKind::kResume) continue;  // they do not change samples
    // Changes discarded when the run ended never took effect.
    if (e.contains("status") && e["status"] == commandStatusName(CommandStatus::kDiscarded)) continue;
    if (!e.contains("step") || !e["step"].is_number_unsigned())
      throw Error(ErrorKind::kInvalidInput, "invalid_type", path + ".step must be a non-negative integer", path + ".step");
    if (*kind == CommandKind::kStop) {
      // A stop takes effect at once, after the step it was logged at.
      const auto step = e["step"].get<std::uint64_t>();
      if (o.stop_step == 0 || step < o.stop_step) o.stop_step = step;
      continue;
    }
    ScheduledChange change;
    change.step = e["step"].get<std::uint64_t>();
    if (change.step == 0)
      throw Error(ErrorKind::kInvalidInput, "out_of_range", path + ".step must be at least 1", path + ".step");
    if (*kind == CommandKind::kGains) {
      if (!e.contains("gains")) throw Error(ErrorKind::kInvalidInput, "missing_field", path + ".gains is required", path + ".gains");
      gains = io::gainsFromJson(gains, e["gains"], path + ".gains", names);
      change.gains = gains;
    } else {
      if (!e.contains("disturbance"))
        throw Error(ErrorKind::kInvalidInput, "missing_field", path + ".disturbance is required", path + ".disturbance");
      change.disturbance =
          io::disturbanceFromJson(e["disturbance"], path + ".disturbance", scenario.coordinates(), names);
    }
    out.push_back(std::move(change));
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const ScheduledChange& a, const ScheduledChange& b) { return a.step < b.step; });
  o.replay = std::move(out);
}

}  // namespace

const char* modeName(RunMode mode) { return mode == RunMode::kFast ? "fast" : "realtime"; }

std::uint64_t decimationSteps(double hz, double dt) {
  if (!(hz > 0.0) || !(dt > 0.0)) return 1;
  const double steps = std::round(1.0 / (hz * dt));
  return steps < 1.0 ? 1 : static_cast<std::uint64_t>(steps);
}

SessionSpec parseSessionSpec(const json& body, const ServerDefaults& defaults) {
  if (!body.is_object())
    throw Error(ErrorKind::kInvalidInput, "invalid_type", "the request body must be a JSON object", "");
  static const std::set<std::string> known = {"scenario", "mode", "rate", "stream_hz",
                                              "dds_hz", "history_hz", "archive_hz", "replay",
                                              "replay_of", "controls", "convergence"};
  for (const auto& [key, value] : body.items()) {
    if (!known.count(key))
      throw Error(ErrorKind::kInvalidInput, "unknown_field",
                     "unknown field '" + key +
                         "' (expected scenario, mode, rate, stream_hz, dds_hz, history_hz, archive_hz, replay, replay_of, controls, convergence)",
                     key);
  }
  if (!body.contains("scenario"))
    throw Error(ErrorKind::kInvalidInput, "missing_field", "scenario is required (e.g. {\"preset\": \"paper\"})", "scenario");
  if (!body["scenario"].is_object())
    throw Error(ErrorKind::kInvalidInput, "invalid_type", "scenario must be an object", "scenario");

  SessionSpec spec;
  try {
    spec.scenario = std::make_unique<sim::Scenario>(io::scenarioFromJson(body["scenario"]));
    // Sessions, the archive, exports, replays and Foxglove take any 6 + n vehicle. An
    // external controller's wire formats (the binary frame, the controller protocol, DDS,
    // the applied-control log) still carry the paper vehicle's 8 coordinates, so an
    // external law needs the closed form until they are sized 6 + n.
    if (spec.scenario->externalControl()) sim::requireClosedFormModel(*spec.scenario, "an external controller on the server");
  } catch (const Error& e) {
    throw e.under("scenario");  // the scenario reader names paths from the scenario's root
  }

  RunOptions& o = spec.options;
  if (body.contains("mode")) {
    const json& m = body["mode"];
    if (!m.is_string())
      throw Error(ErrorKind::kInvalidInput, "invalid_type", "mode must be \"realtime\" or \"fast\"", "mode");
    const std::string mode = m.get<std::string>();
    if (mode == "realtime") o.mode = RunMode::kRealtime;
    else if (mode == "fast") o.mode = RunMode::kFast;
    else throw Error(ErrorKind::kInvalidInput, "invalid_value", "mode must be \"realtime\" or \"fast\", got \"" + mode + "\"", "mode");
  }
  o.rate = readNumber(body, "rate", 1.0, 0.0, 1000.0);
  o.stream_hz = defaults.stream_hz;
  if (body.contains("stream_hz")) o.stream_hz = requireStreamHz(readNumber(body, "stream_hz", 0.0, -kInf, kInf), "stream_hz");
  o.dds_hz = readNumber(body, "dds_hz", defaults.dds_hz, 0.0, 1e6, true);
  o.history_hz = readNumber(body, "history_hz", defaults.history_hz, 0.0, 1e6);
  o.archive_hz = readNumber(body, "archive_hz", defaults.archive_hz, 0.0, 1e6, true);
  if (body.contains("replay_of")) {
    if (!body["replay_of"].is_string())
      throw Error(ErrorKind::kInvalidInput, "invalid_type", "replay_of must be the id of a run (string)", "replay_of");
    o.replay_of = body["replay_of"].get<std::string>();
  }

  const double duration = spec.scenario->duration;
  if (defaults.max_duration > 0.0 && !(duration <= defaults.max_duration))
    throw Error(ErrorKind::kInvalidInput, "out_of_range",
                   "scenario.duration must be at most " + std::to_string(defaults.max_duration) +
                       " s on this server" + (std::isfinite(duration) ? "" : " (open-ended runs are disabled)"),
                   "scenario.duration");
  if (body.contains("replay")) parseReplay(body["replay"], *spec.scenario, o);
  if (body.contains("convergence")) {
    const json& c = body["convergence"];
    if (!c.is_boolean())
      throw Error(ErrorKind::kInvalidInput, "invalid_type", "convergence must be true or false", "convergence");
    o.convergence = c.get<bool>();
  }
  if (o.convergence) {
    if (o.mode != RunMode::kFast)
      throw Error(ErrorKind::kInvalidInput, "invalid_value", "convergence needs \"mode\": \"fast\"", "convergence");
    if (!o.replay.empty() || o.stop_step != 0 || !o.replay_of.empty())
      throw Error(ErrorKind::kInvalidInput, "invalid_value",
                  "convergence checks the scenario as submitted and cannot be combined with a replay", "convergence");
    try {
      sim::validateForConvergence(*spec.scenario);
    } catch (const Error& e) {
      throw e.under("scenario");
    }
  }
  if (body.contains("controls")) {
    if (!spec.scenario->externalControl())
      throw Error(ErrorKind::kInvalidInput, "invalid_value",
                  "controls (an applied-control log) replays only a scenario with controller.type = \"external\"", "controls");
    const json& entries = body["controls"];
    if (!entries.is_array())
      throw Error(ErrorKind::kInvalidInput, "invalid_type", "controls must be an array of {step, seq, u}", "controls");
    std::vector<AppliedControl> controls;
    controls.reserve(entries.size());
    for (std::size_t i = 0; i < entries.size(); ++i)
      controls.push_back(appliedControlFromJson(entries[i], "controls." + std::to_string(i)));
    std::stable_sort(controls.begin(), controls.end(),
                     [](const AppliedControl& a, const AppliedControl& b) { return a.step < b.step; });
    o.replay_controls = std::move(controls);
  }
  return spec;
}

}  // namespace amsim::engine
