#include "server/engine/session.hpp"

#include "server/engine/api_error.hpp"
#include "server/engine/frame_writer.hpp"
#include "server/engine/wall_clock.hpp"
#include "server/io/field_error.hpp"
#include "server/io/result_json.hpp"
#include "server/io/scenario_json.hpp"
#include "server/log/log.hpp"
#include "sim/config_error.hpp"

#include <algorithm>
#include <cmath>

namespace amsim::engine {

using nlohmann::json;

namespace {

json finiteOrNull(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

// Samples handed to the archive at least this often (wall time) while a session runs.
constexpr auto kArchiveFlushInterval = std::chrono::milliseconds(500);
constexpr std::size_t kArchiveChunkSamples = 512;

// Builds the simulation before the members that depend on it; rethrows scenario problems
// as 400s so a client sees the field.
sim::Simulation makeSimulation(const sim::Scenario& scenario) {
  try {
    return sim::Simulation(scenario);
  } catch (const sim::ConfigError& e) {
    throw ApiError(400, "invalid_field", e.what(), "scenario." + e.field());
  } catch (const std::invalid_argument& e) {
    throw ApiError(400, "invalid_field", e.what(), "scenario");
  }
}

}  // namespace

const char* stateName(SessionState state) {
  switch (state) {
    case SessionState::kRunning: return "running";
    case SessionState::kPaused: return "paused";
    case SessionState::kFinished: return "finished";
    case SessionState::kStopped: return "stopped";
    case SessionState::kDiverged: return "diverged";
    case SessionState::kFailed: return "failed";
  }
  return "failed";
}

Session::Session(std::string id, SessionSpec spec, const SessionLimits& limits,
                 ExternalPublisher* publisher, RunArchive* archive)
    : id_(std::move(id)),
      scenario_(std::move(spec.scenario)),
      options_(std::move(spec.options)),
      limits_(limits),
      publisher_(publisher),
      archive_(archive),
      created_unix_(unixNow()),
      total_steps_(scenario_->totalSteps()),
      history_every_(decimationSteps(options_.history_hz, scenario_->dt)),
      dds_every_(decimationSteps(options_.dds_hz, scenario_->dt)),
      archive_every_(decimationSteps(options_.archive_hz, scenario_->dt)),
      steps_per_tick_(std::max<std::uint64_t>(
          1, static_cast<std::uint64_t>(limits.tick * options_.rate / scenario_->dt))),
      sim_(makeSimulation(*scenario_)),
      metrics_(scenario_->metrics) {
  history_.reserve(std::min<std::size_t>(limits_.history_capacity, 1024));
  anchor_wall_ = Clock::now();
  archive_flushed_at_ = anchor_wall_;
  std::lock_guard lock(mutex_);
  if (archive_) {
    archive_chunk_.reserve(kArchiveChunkSamples);
    archive_->runStarted(id_, describeLocked());
  }
  record(sim_.sample());
  if (publisher_) {
    SessionEventInfo info{id_, event_seq_, sim_.time(), "running",
                          std::string(controllerName(scenario_->controllerType())), "created", ""};
    publisher_->publishEvent(info);
  }
}

Session::~Session() {
  std::lock_guard lock(mutex_);
  for (auto& sub : subscribers_) {
    json gone = {{"type", "deleted"}, {"session", id_}};
    sub.channel->pushEvent(std::make_shared<const std::string>(toText(gone)));
  }
}

Session::Clock::time_point Session::dueOf(std::uint64_t step) const {
  const double wall = static_cast<double>(step - anchor_step_) * scenario_->dt / options_.rate;
  return anchor_wall_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wall));
}

std::optional<Session::Clock::time_point> Session::runBatch(Clock::duration budget,
                                                            std::uint64_t& steps_done) {
  steps_done = 0;
  std::lock_guard lock(mutex_);
  if (state_.load() != SessionState::kRunning) return std::nullopt;
  const auto start = Clock::now();
  const auto deadline = start + budget;
  std::uint64_t target = std::numeric_limits<std::uint64_t>::max();
  if (options_.mode == RunMode::kRealtime) {
    const double elapsed = std::chrono::duration<double>(start - anchor_wall_).count();
    target = anchor_step_ + static_cast<std::uint64_t>(std::max(0.0, elapsed * options_.rate / scenario_->dt));
  }
  const std::uint64_t first_step = sim_.steps() + 1;
  Clock::time_point first_done{};
  try {
    while (sim_.steps() < target && state_.load() == SessionState::kRunning) {
      stepOnce();
      ++steps_done;
      if (steps_done == 1 && options_.mode == RunMode::kRealtime) first_done = Clock::now();
      if ((steps_done & 15) == 0 && Clock::now() >= deadline) break;
    }
  } catch (const std::exception& e) {
    enterState(SessionState::kFailed, e.what());
  }
  if (state_.load() != SessionState::kRunning) return std::nullopt;
  const auto end = Clock::now();
  if (!archive_chunk_.empty() && end - archive_flushed_at_ >= kArchiveFlushInterval) flushArchiveChunk();
  if (options_.mode == RunMode::kFast) return Clock::time_point::min();

  if (steps_done > 0) {
    // The batch's worst step: its first (waited longest) or, when catching up, its last.
    const double first = std::chrono::duration<double>(first_done - dueOf(first_step)).count();
    const double last = std::chrono::duration<double>(end - dueOf(sim_.steps())).count();
    lateness_.add(std::max(first, last));
  }
  if (sim_.steps() < target) return end;  // behind: run again as soon as possible
  return dueOf(sim_.steps() + steps_per_tick_);
}

void Session::stepOnce() {
  const std::uint64_t next = sim_.steps() + 1;
  const auto& replay = options_.replay;
  while (replay_next_ < replay.size() && replay[replay_next_].step <= next) {
    const ScheduledChange& change = replay[replay_next_++];
    if (change.step != next) continue;
    if (change.gains) sim_.queueGains(*change.gains);
    if (change.disturbance) sim_.queueDisturbance(*change.disturbance);
  }
  if (!sim_.advance()) {
    enterState(SessionState::kDiverged, sim_.divergenceReason());
    return;
  }
  if (sim_.appliedGains()) markApplied("gains");
  if (sim_.appliedDisturbance()) markApplied("disturbance");
  record(sim_.sample());
  if (total_steps_ > 0 && sim_.steps() >= total_steps_) {
    enterState(SessionState::kFinished, "");
  } else if (options_.stop_step > 0 && sim_.steps() >= options_.stop_step) {
    enterState(SessionState::kStopped, "stopped as in the replayed command log");
  }
}

void Session::record(const sim::Sample& s) {
  metrics_.add(s);
  if (s.step % history_every_ == 0 && limits_.history_capacity > 0) {
    if (history_.size() < limits_.history_capacity) {
      history_.push_back(s);
    } else {
      history_[history_head_] = s;
      history_head_ = (history_head_ + 1) % history_.size();
    }
    ++history_recorded_;
  }
  if (!subscribers_.empty()) fanOut(s);
  if (publisher_ && s.step % dds_every_ == 0) publisher_->publishSample(id_, s.step, s);
  if (archive_ && s.step % archive_every_ == 0) {
    archive_chunk_.push_back(s);
    if (archive_chunk_.size() >= kArchiveChunkSamples) flushArchiveChunk();
  }
}

void Session::flushArchiveChunk() {
  archive_flushed_at_ = Clock::now();
  if (archive_chunk_.empty()) return;
  const std::size_t n = archive_chunk_.size();
  if (!archive_->appendSamples(id_, std::move(archive_chunk_))) archive_samples_dropped_ += n;
  archive_chunk_ = {};
  archive_chunk_.reserve(kArchiveChunkSamples);
}

void Session::fanOut(const sim::Sample& s) {
  Frame frame;
  bool any_closed = false;
  for (auto& sub : subscribers_) {
    if (sub.channel->closed()) {
      any_closed = true;
      continue;
    }
    if (s.step < sub.next_step) continue;
    if (!frame) {
      std::string text;
      writeSampleFrame(text, s, id_, unixNow());
      frame = std::make_shared<const std::string>(std::move(text));
    }
    sub.channel->pushTelemetry(frame);
    sub.next_step = (s.step / sub.every + 1) * sub.every;
  }
  if (any_closed)
    std::erase_if(subscribers_, [](const Subscriber& sub) { return sub.channel->closed(); });
}

void Session::markApplied(const std::string& kind) {
  for (auto& c : commands_) {
    if (c.kind != kind || c.status != "queued") continue;
    c.status = "applied";
    c.t = sim_.time();
    c.step = sim_.steps();
    const json command = commandJson(c);
    emitEvent({{"type", "command"}, {"session", id_}, {"command", command}});
    if (archive_) archive_->commandChanged(id_, command);
  }
}

void Session::enterState(SessionState state, const std::string& reason) {
  state_.store(state);
  reason_ = reason;
  if (state == SessionState::kRunning) {
    anchor_wall_ = Clock::now();
    anchor_step_ = sim_.steps();
  }
  if (isTerminal(state)) {
    for (auto& c : commands_) {
      if (c.status != "queued") continue;
      c.status = "discarded";
      if (archive_) archive_->commandChanged(id_, commandJson(c));
    }
  }
  emitEvent(stateEvent());
  if (isTerminal(state))
    log::info("session_ended", {{"id", id_}, {"state", stateName(state)}, {"t", sim_.time()},
                                {"steps", sim_.steps()}, {"reason", reason}});
  if (archive_) {
    json transition = {{"state", stateName(state)}, {"reason", reason}, {"t", sim_.time()},
                       {"steps", sim_.steps()},     {"at", unixNow()}};
    archive_->stateChanged(id_, transition);
    if (isTerminal(state)) {
      flushArchiveChunk();
      archive_->runEnded(id_, describeLocked());
    }
  }
  if (publisher_) {
    SessionEventInfo info{id_, ++event_seq_, sim_.time(), stateName(state),
                          std::string(controllerName(scenario_->controllerType())), reason, ""};
    if (isTerminal(state)) info.metrics_json = toText(io::metricsToJson(metrics_.summary()));
    publisher_->publishEvent(info);
  }
}

json Session::stateEvent() const {
  const SessionState s = state_.load();
  json e = {{"type", "state"}, {"session", id_}, {"state", stateName(s)},
            {"t", sim_.time()},   {"steps", sim_.steps()}};
  if (!reason_.empty()) e["reason"] = reason_;
  if (isTerminal(s)) e["metrics"] = io::metricsToJson(metrics_.summary());
  return e;
}

void Session::emitEvent(const json& event) {
  if (subscribers_.empty()) return;
  auto frame = std::make_shared<const std::string>(toText(event));
  for (auto& sub : subscribers_) sub.channel->pushEvent(frame);
}

json Session::commandJson(const Command& c) const {
  json j = {{"seq", c.seq},           {"kind", c.kind}, {"status", c.status},
            {"requested_t", c.requested_t}, {"t", c.t},       {"step", c.step}};
  for (const auto& [k, v] : c.detail.items()) j[k] = v;
  return j;
}

json Session::latenessJson() const {
  if (options_.mode == RunMode::kFast) return nullptr;
  return {{"last", lateness_.last()},
          {"p50", lateness_.quantile(0.5)},
          {"p99", lateness_.quantile(0.99)},
          {"max", lateness_.max()},
          {"batches", lateness_.count()}};
}

void Session::requireLive(const char* what) const {
  const SessionState s = state_.load();
  if (isTerminal(s))
    throw ApiError(409, "session_ended",
                   std::string("cannot ") + what + ": session " + id_ + " is " + stateName(s), "");
}

Session::Command& Session::logCommand(const std::string& kind, json detail, bool immediate) {
  Command c;
  c.seq = commands_.size() + 1;
  c.kind = kind;
  c.requested_t = sim_.time();
  c.status = immediate ? "applied" : "queued";
  // A queued change takes effect at the end of the next integration step (sim/simulation.hpp).
  c.step = immediate ? sim_.steps() : sim_.steps() + 1;
  c.t = immediate ? sim_.time() : static_cast<double>(c.step) * scenario_->dt;
  c.detail = std::move(detail);
  commands_.push_back(std::move(c));
  if (archive_) archive_->commandChanged(id_, commandJson(commands_.back()));
  return commands_.back();
}

json Session::patchGains(const json& patch) {
  if (!patch.is_object())
    throw ApiError(400, "invalid_type", "gains must be an object of gain names to values", "gains");
  std::lock_guard lock(mutex_);
  requireLive("change gains");
  ControllerGains gains;
  try {
    gains = io::gainsFromJson(sim_.gainsAfterQueued(), patch, "gains");
  } catch (const io::FieldError& e) {
    throw ApiError(400, e.code(), e.what(), e.path());
  } catch (const GainError& e) {
    throw ApiError(400, "invalid_field", e.what(), "gains." + e.gain());
  } catch (const std::invalid_argument& e) {
    throw ApiError(400, "invalid_field", e.what(), "gains");
  }
  sim_.queueGains(gains);
  Command& c = logCommand("gains", {{"patch", patch}, {"gains", io::gainsToJson(gains)}}, false);
  return commandJson(c);
}

json Session::patchDisturbance(const json& terms) {
  std::lock_guard lock(mutex_);
  requireLive("change the disturbance");
  sim::Disturbance d;
  try {
    d = io::disturbanceFromJson(terms, "disturbance");
  } catch (const io::FieldError& e) {
    throw ApiError(400, e.code(), e.what(), e.path());
  } catch (const std::invalid_argument& e) {
    throw ApiError(400, "invalid_field", e.what(), "disturbance");
  }
  sim_.queueDisturbance(d);
  Command& c = logCommand("disturbance", {{"disturbance", io::disturbanceToJson(d)}}, false);
  return commandJson(c);
}

json Session::pause() {
  std::lock_guard lock(mutex_);
  requireLive("pause");
  if (state_.load() == SessionState::kPaused)
    throw ApiError(409, "already_paused", "session " + id_ + " is already paused", "");
  Command& c = logCommand("pause", json::object(), true);
  json out = commandJson(c);
  enterState(SessionState::kPaused, "");
  return out;
}

json Session::resume() {
  std::lock_guard lock(mutex_);
  requireLive("resume");
  if (state_.load() == SessionState::kRunning)
    throw ApiError(409, "not_paused", "session " + id_ + " is not paused", "");
  Command& c = logCommand("resume", json::object(), true);
  json out = commandJson(c);
  enterState(SessionState::kRunning, "");
  return out;
}

json Session::stop() {
  std::lock_guard lock(mutex_);
  requireLive("stop");
  Command& c = logCommand("stop", json::object(), true);
  json out = commandJson(c);
  enterState(SessionState::kStopped, "stopped by request");
  return out;
}

json Session::commandLog() const {
  std::lock_guard lock(mutex_);
  json list = json::array();
  for (const auto& c : commands_) list.push_back(commandJson(c));
  return {{"session", id_}, {"commands", list}};
}

json Session::replayBody() const {
  std::lock_guard lock(mutex_);
  json replay = json::array();
  for (const auto& c : commands_) replay.push_back(commandJson(c));
  return {{"scenario", io::scenarioToJson(*scenario_)},
          {"mode", modeName(options_.mode)},
          {"rate", options_.rate},
          {"stream_hz", options_.stream_hz},
          {"dds_hz", options_.dds_hz},
          {"history_hz", options_.history_hz},
          {"archive_hz", options_.archive_hz},
          {"replay", std::move(replay)}};
}

json Session::brief() const {
  std::lock_guard lock(mutex_);
  return briefLocked();
}

json Session::briefLocked() const {
  const SessionState s = state_.load();
  json j = {{"id", id_},
            {"state", stateName(s)},
            {"controller", std::string(controllerName(scenario_->controllerType()))},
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
  j["metrics"] = io::metricsToJson(metrics_.summary());
  j["gains"] = io::gainsToJson(sim_.gains());
  j["disturbance"] = io::disturbanceToJson(sim_.disturbance());
  j["scenario"] = io::scenarioToJson(*scenario_);
  j["subscribers"] = subscribers_.size();
  j["commands"] = commands_.size();
  j["history"] = {{"retained", history_.size()},
                  {"capacity", limits_.history_capacity},
                  {"every_steps", history_every_},
                  {"recorded", history_recorded_}};
  if (publisher_) j["dds"] = publisher_->counters(id_);
  else j["dds"] = nullptr;
  if (archive_) {
    json a = archive_->status(id_);
    a["every_steps"] = archive_every_;
    if (archive_samples_dropped_ > 0) a["samples_dropped"] = archive_samples_dropped_;
    j["archive"] = std::move(a);
  } else {
    j["archive"] = nullptr;
  }
  return j;
}

std::string Session::samples(const SampleQuery& q) const {
  std::vector<sim::Sample> picked;
  std::size_t retained = 0;
  {
    std::lock_guard lock(mutex_);
    retained = history_.size();
    SamplePicker picker(q);
    for (std::size_t i = 0; i < history_.size(); ++i) {
      const sim::Sample& s = history_[(history_head_ + i) % history_.size()];
      if (picker.wants(s)) picked.push_back(s);
    }
  }
  return renderSamples(id_, picked, q,
                       {{"source", "memory"},
                        {"retained", retained},
                        {"capacity", limits_.history_capacity},
                        {"every_steps", history_every_}});
}

void Session::subscribe(const std::shared_ptr<ClientChannel>& channel, double hz) {
  std::lock_guard lock(mutex_);
  const std::uint64_t every = decimationSteps(hz > 0.0 ? hz : options_.stream_hz, scenario_->dt);
  std::erase_if(subscribers_, [&](const Subscriber& s) { return s.channel->id() == channel->id(); });
  subscribers_.push_back({channel, every, (sim_.steps() / every + 1) * every});
  channel->pushEvent(std::make_shared<const std::string>(toText(stateEvent())));
}

void Session::unsubscribe(std::uint64_t channel_id) {
  std::lock_guard lock(mutex_);
  std::erase_if(subscribers_, [&](const Subscriber& s) { return s.channel->id() == channel_id; });
}

std::size_t Session::subscriberCount() const {
  std::lock_guard lock(mutex_);
  return subscribers_.size();
}

LatenessHistogram Session::lateness() const {
  std::lock_guard lock(mutex_);
  return lateness_;
}

}  // namespace amsim::engine
