// The session's JSON views: its description and brief (GET /api/sessions[/{id}]), the
// command log, the body that replays it, its state events and its samples. Each runs with
// the session's lock held, so a view is one consistent instant of the run.
#include "server/engine/session.hpp"

#include "server/io/result_json.hpp"
#include "server/io/scenario_json.hpp"

#include <cmath>

namespace amsim::engine {

using nlohmann::json;

namespace {

json finiteOrNull(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

}  // namespace

json Session::commandLog() const {
  std::lock_guard lock(mutex_);
  json j = {{"session", id_}, {"commands", commands_.toJson()}};
  if (scenario_->externalControl()) j["controls"] = appliedControlsJson();
  return j;
}

json Session::appliedControlsJson() const { return appliedControlsToJson(applied_); }

json Session::replayBody() const {
  std::lock_guard lock(mutex_);
  json body = {{"scenario", io::scenarioToJson(*scenario_)},
               {"mode", modeName(options_.mode)},
               {"rate", options_.rate},
               {"stream_hz", options_.stream_hz},
               {"dds_hz", options_.dds_hz},
               {"history_hz", options_.history_hz},
               {"archive_hz", options_.archive_hz},
               {"replay", commands_.toJson()}};
  if (scenario_->externalControl()) body["controls"] = appliedControlsJson();
  return body;
}

json Session::brief() const {
  std::lock_guard lock(mutex_);
  return briefLocked();
}

json Session::briefLocked() const {
  const SessionState s = state_.load();
  json j = {{"id", id_},
            {"state", stateName(s)},
            {"controller", std::string(scenario_->controllerName())},
            {"scenario_name", scenario_->name},
            {"mode", modeName(options_.mode)},
            {"rate", options_.rate},
            {"t", sim_.time()},
            {"steps", sim_.steps()},
            {"duration", finiteOrNull(scenario_->duration)},
            {"lateness", latenessJson()},
            {"created_at", created_unix_}};
  if (!reason_.empty()) j["reason"] = reason_;
  if (!options_.replay_of.empty()) j["replay_of"] = options_.replay_of;
  if (!options_.study.is_null()) j["study"] = options_.study;
  j["archived"] = false;
  return j;
}

json Session::describe() const {
  std::lock_guard lock(mutex_);
  return describeLocked();
}

json Session::describeLocked() const {
  json j = briefLocked();
  j["stream_hz"] = options_.stream_hz;
  j["dds_hz"] = options_.dds_hz;
  j["history_hz"] = options_.history_hz;
  j["archive_hz"] = options_.archive_hz;
  j["dt"] = scenario_->dt;
  j["total_steps"] = total_steps_ > 0 ? json(total_steps_) : json(nullptr);
  j["metrics"] = io::metricsToJson(metrics_.summary(), sim_.coordinateNames());
  // With the convergence option: null until the check has run.
  if (options_.convergence) j["convergence"] = convergence_ ? *convergence_ : json(nullptr);
  j["gains"] = scenario_->externalControl() ? json(nullptr) : io::gainsToJson(sim_.gains());
  j["controller_link"] = controllerLinkLocked();
  j["disturbance"] = io::disturbanceToJson(sim_.disturbance());
  j["scenario"] = io::scenarioToJson(*scenario_);
  j["coordinates"] = sim_.coordinateNames();
  j["vehicle"] = vehicle_;
  j["subscribers"] = subscribers_.size();
  j["commands"] = commands_.size();
  j["history"] = {{"retained", history_.retained()},
                  {"capacity", history_.capacity()},
                  {"every_steps", history_.everySteps()},
                  {"recorded", history_.recorded()},
                  {"released", history_.released()}};
  j["dds"] = bus_ ? bus_->counters() : json(nullptr);
  if (archive_) {
    json a = archive_->status(id_);
    archive_feed_->annotate(a);
    j["settled"] = settled_.load() || settledLocked(&a);
    j["archive"] = std::move(a);
  } else {
    j["settled"] = settled_.load() || settledLocked(nullptr);
    j["archive"] = nullptr;
  }
  return j;
}

io::SampleSet Session::samples(const SampleQuery& q) const {
  std::lock_guard lock(mutex_);
  return history_.pick(q);
}

json Session::stateEvent() const {
  const SessionState s = state_.load();
  json e = {{"type", "state"}, {"session", id_}, {"state", stateName(s)},
            {"t", sim_.time()},   {"steps", sim_.steps()}};
  if (!reason_.empty()) e["reason"] = reason_;
  if (isTerminal(s)) e["metrics"] = io::metricsToJson(metrics_.summary(), sim_.coordinateNames());
  return e;
}

json Session::latenessJson() const {
  if (options_.mode == RunMode::kFast) return nullptr;
  return {{"last", lateness_.last()},
          {"p50", lateness_.quantile(0.5)},
          {"p99", lateness_.quantile(0.99)},
          {"max", lateness_.max()},
          {"resolution", LatenessHistogram::resolution()},
          {"batches", lateness_.count()}};
}

}  // namespace amsim::engine
