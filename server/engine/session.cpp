#include "server/engine/session.hpp"

#include "server/engine/convergence.hpp"

#include "server/engine/frame_writer.hpp"
#include "server/engine/run_record.hpp"
#include "server/io/json_text.hpp"
#include "server/io/result_json.hpp"
#include "server/io/scenario_json.hpp"
#include "server/log/log.hpp"
#include "sim/core/error.hpp"

#include <algorithm>
#include <cmath>

namespace amsim::engine {

using nlohmann::json;

namespace {

// Builds the simulation before the members that depend on it; scenario problems are
// rooted at "scenario" so a client sees the field.
sim::Simulation makeSimulation(const sim::Scenario& scenario) {
  try {
    return sim::Simulation(scenario);
  } catch (const Error& e) {
    throw e.under("scenario");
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
                 ExternalPublisher* publisher, RunArchive* archive, SessionScheduler* scheduler)
    : id_(std::move(id)),
      scenario_(std::move(spec.scenario)),
      options_(std::move(spec.options)),
      limits_(limits),
      publisher_(publisher),
      archive_(archive),
      scheduler_(scheduler),
      created_unix_(unixNow()),
      total_steps_(scenario_->totalSteps()),
      dds_every_(decimationSteps(options_.dds_hz, scenario_->dt)),
      steps_per_tick_(std::max<std::uint64_t>(
          1, static_cast<std::uint64_t>(limits.tick * options_.rate / scenario_->dt))),
      sim_(makeSimulation(*scenario_)),
      metrics_(scenario_->metrics, scenario_->actuators.limits),
      history_(limits.history_capacity, decimationSteps(options_.history_hz, scenario_->dt)) {
  anchor_wall_ = Clock::now();
  std::lock_guard lock(mutex_);
  if (archive_) {
    archive_feed_.emplace(*archive_, id_, decimationSteps(options_.archive_hz, scenario_->dt));
    archive_->runStarted(id_, describeLocked());
  }
  record(sim_.sample());
  if (publisher_) {
    SessionEventInfo info{id_, event_seq_, sim_.time(), "running",
                          std::string(control::controllerName(scenario_->controllerType())), "created", ""};
    publisher_->publishEvent(info);
  }
  if (options_.convergence) startConvergenceCheck();
}

void Session::startConvergenceCheck() {
  // Its own threads, beside the pool: the check is three batch runs of the submitted
  // scenario, independent of this session's live commands.
  convergence_worker_ = std::jthread([this] {
    json result;
    try {
      ConvergenceCallbacks callbacks;
      callbacks.cancelled = [this] { return convergence_cancelled_.load(); };
      const ConvergenceReport report = checkConvergence(*scenario_, {}, callbacks);
      result = convergenceToJson(report);
    } catch (const ConvergenceCancelled&) {
      return;
    } catch (const std::exception& e) {
      result = {{"error", e.what()}};
    }
    std::lock_guard lock(mutex_);
    convergence_ = std::move(result);
  });
}

Session::~Session() {
  convergence_cancelled_ = true;
  if (convergence_worker_.joinable()) convergence_worker_.join();
  std::lock_guard lock(mutex_);
  const json gone = {{"type", "deleted"}, {"session", id_}};
  const Frame text = std::make_shared<const std::string>(io::toText(gone));
  for (auto& sub : subscribers_) deliverEvent(sub, gone, text);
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
  if (archive_feed_) archive_feed_->flushIfDue(end);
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
  if (sim_.appliedGains()) markApplied(CommandKind::kGains);
  if (sim_.appliedDisturbance()) markApplied(CommandKind::kDisturbance);
  record(sim_.sample());
  if (total_steps_ > 0 && sim_.steps() >= total_steps_) {
    enterState(SessionState::kFinished, "");
  } else if (options_.stop_step > 0 && sim_.steps() >= options_.stop_step) {
    enterState(SessionState::kStopped, "stopped as in the replayed command log");
  }
}

void Session::record(const sim::Sample& s) {
  metrics_.add(s);
  history_.record(s);
  if (!subscribers_.empty()) fanOut(s);
  if (publisher_ && s.step % dds_every_ == 0) publisher_->publishSample(id_, s.step, s);
  if (archive_feed_) archive_feed_->record(s);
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
    sub.next_step = (s.step / sub.every + 1) * sub.every;
    if (sub.encoder) {
      sub.encoder->sample(s, *sub.channel);
      continue;
    }
    if (!frame) {
      std::string text;
      writeSampleFrame(text, s, id_, unixNow());
      frame = std::make_shared<const std::string>(std::move(text));
    }
    sub.channel->pushTelemetry(frame);
  }
  if (any_closed)
    std::erase_if(subscribers_, [](const Subscriber& sub) { return sub.channel->closed(); });
}

void Session::markApplied(CommandKind kind) {
  commands_.markApplied(kind, sim_.steps(), sim_.time(), [&](const Command& c) {
    const json command = commandToJson(c);
    emitEvent({{"type", "command"}, {"session", id_}, {"command", command}});
    if (archive_) archive_->commandChanged(id_, command);
  });
}

void Session::enterState(SessionState state, const std::string& reason) {
  state_.store(state);
  reason_ = reason;
  if (state == SessionState::kRunning) {
    anchor_wall_ = Clock::now();
    anchor_step_ = sim_.steps();
  }
  if (isTerminal(state)) commands_.discardQueued([&](const Command& c) { commandChanged(c); });
  emitEvent(stateEvent());
  if (isTerminal(state))
    log::info("session_ended", {{"id", id_}, {"state", stateName(state)}, {"t", sim_.time()},
                                {"steps", sim_.steps()}, {"reason", reason}});
  if (archive_) {
    archive_->stateChanged(id_, {stateName(state), reason, sim_.time(), sim_.steps(), unixNow()});
    if (isTerminal(state)) {
      archive_feed_->flush();
      archive_->runEnded(id_, describeLocked());
    }
  }
  if (publisher_) {
    SessionEventInfo info{id_, ++event_seq_, sim_.time(), stateName(state),
                          std::string(control::controllerName(scenario_->controllerType())), reason, ""};
    if (isTerminal(state)) info.metrics_json = io::toText(io::metricsToJson(metrics_.summary()));
    publisher_->publishEvent(info);
  }
}

void Session::emitEvent(const json& event) {
  if (subscribers_.empty()) return;
  auto frame = std::make_shared<const std::string>(io::toText(event));
  for (auto& sub : subscribers_) deliverEvent(sub, event, frame);
}

void Session::deliverEvent(Subscriber& sub, const json& event, const Frame& text) {
  if (sub.encoder) sub.encoder->event(event, sim_.time(), *sub.channel);
  else sub.channel->pushEvent(text);
}

void Session::requireLive(const char* what) const {
  const SessionState s = state_.load();
  if (isTerminal(s))
    throw Error(ErrorKind::kConflict, "session_ended",
                   std::string("cannot ") + what + ": session " + id_ + " is " + stateName(s), "");
}

json Session::logCommand(CommandKind kind, json detail, bool immediate) {
  const Command& c = commands_.add(kind, std::move(detail), immediate, sim_.steps(), sim_.time(), scenario_->dt);
  commandChanged(c);
  return commandToJson(c);
}

void Session::commandChanged(const Command& c) {
  if (archive_) archive_->commandChanged(id_, commandToJson(c));
}

json Session::patchGains(const json& patch) {
  if (!patch.is_object())
    throw Error(ErrorKind::kInvalidInput, "invalid_type", "gains must be an object of gain names to values", "gains");
  std::lock_guard lock(mutex_);
  requireLive("change gains");
  const control::ControllerGains gains = io::gainsFromJson(sim_.gainsAfterQueued(), patch, "gains");
  sim_.queueGains(gains);
  return logCommand(CommandKind::kGains, {{"patch", patch}, {"gains", io::gainsToJson(gains)}}, false);
}

json Session::patchDisturbance(const json& terms) {
  std::lock_guard lock(mutex_);
  requireLive("change the disturbance");
  const sim::Disturbance d = io::disturbanceFromJson(terms, "disturbance");
  sim_.queueDisturbance(d);
  return logCommand(CommandKind::kDisturbance, {{"disturbance", io::disturbanceToJson(d)}}, false);
}

json Session::pause() {
  std::lock_guard lock(mutex_);
  requireLive("pause");
  if (state_.load() == SessionState::kPaused)
    throw Error(ErrorKind::kConflict, "already_paused", "session " + id_ + " is already paused", "");
  json out = logCommand(CommandKind::kPause, json::object(), true);
  enterState(SessionState::kPaused, "");
  return out;
}

json Session::resume() {
  json out;
  {
    std::lock_guard lock(mutex_);
    requireLive("resume");
    if (state_.load() == SessionState::kRunning)
      throw Error(ErrorKind::kConflict, "not_paused", "session " + id_ + " is not paused", "");
    out = logCommand(CommandKind::kResume, json::object(), true);
    enterState(SessionState::kRunning, "");
  }
  // Outside the lock: the scheduler checks runnable() and may hand it to a worker at once.
  if (scheduler_) scheduler_->schedule(shared_from_this());
  return out;
}

json Session::stop() {
  std::lock_guard lock(mutex_);
  requireLive("stop");
  json out = logCommand(CommandKind::kStop, json::object(), true);
  enterState(SessionState::kStopped, "stopped by request");
  return out;
}

void Session::subscribe(const std::shared_ptr<ClientChannel>& channel, double hz,
                        std::shared_ptr<FrameEncoder> encoder) {
  std::lock_guard lock(mutex_);
  const std::uint64_t every = decimationSteps(hz > 0.0 ? hz : options_.stream_hz, scenario_->dt);
  std::erase_if(subscribers_, [&](const Subscriber& s) { return s.channel->id() == channel->id(); });
  subscribers_.push_back({channel, std::move(encoder), every, (sim_.steps() / every + 1) * every});
  const json state = stateEvent();
  deliverEvent(subscribers_.back(), state, std::make_shared<const std::string>(io::toText(state)));
}

control::ControllerGains Session::gains() const {
  std::lock_guard lock(mutex_);
  return sim_.gainsAfterQueued();
}

double Session::simTime() const {
  std::lock_guard lock(mutex_);
  return sim_.time();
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
