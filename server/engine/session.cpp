#include "server/engine/session.hpp"

#include "server/engine/frame_writer.hpp"
#include "server/engine/run_record.hpp"
#include "server/io/json_text.hpp"
#include "server/io/result_json.hpp"
#include "server/io/scenario_json.hpp"
#include "server/io/vehicle_description.hpp"
#include "server/log/log.hpp"
#include "sim/convergence.hpp"
#include "sim/core/error.hpp"

#include <algorithm>
#include <exception>
#include <limits>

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

// Wall seconds between a real-time session's batches: the server's tick, or the control
// period of an external controller in latest mode when that is shorter. Its requests are
// due at each control instant; a batch covering several instants would send their
// requests back to back, and every one but the first would be late by construction.
// The units the bus's readers are told: m for lengths, rad for angles.
std::vector<std::string> coordinateUnits(const sim::Scenario& scenario) {
  std::vector<std::string> units;
  for (bool linear : sim::linearCoordinates(scenario)) units.emplace_back(linear ? "m" : "rad");
  return units;
}

double batchPeriod(const SessionLimits& limits, const sim::Scenario& scenario, const RunOptions& options) {
  const auto& external = scenario.controller.external;
  if (!external || external->sync != sim::ControlSync::kLatest) return limits.tick;
  const double control_wall = static_cast<double>(scenario.stepsPerControl()) * scenario.dt / options.rate;
  return std::min(limits.tick, control_wall);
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
          1, static_cast<std::uint64_t>(batchPeriod(limits, *scenario_, options_) * options_.rate / scenario_->dt))),
      tick_(std::chrono::duration_cast<Clock::duration>(
          std::chrono::duration<double>(batchPeriod(limits, *scenario_, options_)))),
      sim_(makeSimulation(*scenario_)),
      metrics_(scenario_->metrics, scenario_->actuators.limits),
      vehicle_(io::scenarioVehicleDescription(*scenario_)),
      history_(limits.history_capacity, decimationSteps(options_.history_hz, scenario_->dt)),
      bus_(publisher ? publisher->openSession(id_, sim_.coordinateNames(), coordinateUnits(*scenario_)) : nullptr) {
  anchor_wall_ = nextTickBoundary(Clock::now());
  if (scenario_->externalControl()) {
    if (!options_.replay_controls) {
      link_.emplace(*scenario_->controller.external, sim_.coordinates());
      if (onBus() && publisher_->controllerMatched()) {
        link_->dds_matched = true;
        ++link_->counters.connects;
      }
      if (onBus()) {  // a batch decides one request, or a few when it catches up
        bus_outbox_.reserve(4);
        bus_writing_.reserve(4);
      }
    }
    const std::uint64_t instants = total_steps_ / static_cast<std::uint64_t>(scenario_->stepsPerControl()) + 1;
    applied_.reserve(std::min<std::uint64_t>(instants, std::uint64_t{1} << 20));
  }
  std::lock_guard lock(mutex_);
  if (archive_) {
    archive_feed_.emplace(*archive_, id_, decimationSteps(options_.archive_hz, scenario_->dt));
    archive_->runStarted(id_, describeLocked());
  }
  if (!sim_.awaitingControl()) record(sim_.sample());  // else sample 0 waits for its u
  if (bus_) {
    SessionEventInfo info{id_, event_seq_, sim_.time(), "running",
                          std::string(scenario_->controllerName()), "created", ""};
    bus_->publishEvent(info);
  }
  if (options_.convergence) startConvergenceCheck();
}

void Session::startConvergenceCheck() {
  // Its own threads, beside the pool: the check is three batch runs of the submitted
  // scenario, independent of this session's live commands.
  convergence_worker_ = std::thread([this] {
    json result;
    try {
      sim::ConvergenceCallbacks callbacks;
      callbacks.cancelled = [this] { return convergence_cancelled_.load(); };
      const sim::ConvergenceReport report = sim::checkConvergence(*scenario_, {}, callbacks);
      result = io::convergenceToJson(report);
    } catch (const sim::ConvergenceCancelled&) {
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
  // Dropped before settle() saw the bus drained (shutdown, a deletion, an eviction): the
  // archive gets the final description with the counts as they are.
  if (run_end_pending_) archive_->runEnded(id_, finalDescription());
  const json gone = {{"type", "deleted"}, {"session", id_}};
  const Frame text = std::make_shared<const std::string>(io::toText(gone));
  for (auto& sub : subscribers_) deliverEvent(sub, gone, text);
}

Session::Clock::time_point Session::nextTickBoundary(Clock::time_point t) const {
  if (options_.mode != RunMode::kRealtime || tick_.count() <= 0) return t;
  const auto since_epoch = t.time_since_epoch();
  const auto ticks = (since_epoch + tick_ - Clock::duration(1)) / tick_;
  return Clock::time_point(ticks * tick_);
}

Session::Clock::time_point Session::dueOf(std::uint64_t step) const {
  const double wall = static_cast<double>(step - anchor_step_) * scenario_->dt / options_.rate;
  // Rounded, not truncated: with aligned anchors, sessions at the same instant must get the
  // same due time to the nanosecond, or a worker would sleep again for the odd one.
  return anchor_wall_ + std::chrono::round<Clock::duration>(std::chrono::duration<double>(wall));
}

std::optional<Session::Clock::time_point> Session::runBatch(Clock::duration budget,
                                                            std::uint64_t& steps_done) {
  std::unique_lock lock(mutex_);
  const auto next = runBatchLocked(budget, steps_done);
  if (!bus_outbox_.empty()) writeBusRequests(lock);
  return next;
}

std::optional<Session::Clock::time_point> Session::runBatchLocked(Clock::duration budget,
                                                                  std::uint64_t& steps_done) {
  steps_done = 0;
  if (state_.load() != SessionState::kRunning) return std::nullopt;
  const auto start = Clock::now();
  const auto deadline = start + budget;
  // The step the wall clock is at (real time); recomputed after a lockstep wait re-anchors it.
  auto targetAt = [&](Clock::time_point now) {
    if (options_.mode != RunMode::kRealtime) return std::numeric_limits<std::uint64_t>::max();
    const double elapsed = std::chrono::duration<double>(now - anchor_wall_).count();
    return anchor_step_ + static_cast<std::uint64_t>(std::max(0.0, elapsed * options_.rate / scenario_->dt));
  };
  std::uint64_t target = targetAt(start);
  const std::uint64_t first_step = sim_.steps() + 1;
  Clock::time_point first_done{};
  Clock::time_point wait_until{};
  try {
    while (state_.load() == SessionState::kRunning) {
      if (sim_.awaitingControl()) {
        const auto anchored = anchor_wall_;
        if (!serveControl(wait_until)) break;
        if (anchor_wall_ != anchored) target = targetAt(anchor_wall_);
        continue;
      }
      if (sim_.steps() >= target) break;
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
  if (waiting_) return wait_until;  // or sooner: the command's arrival wakes it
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
  if (!sim_.awaitingControl()) completeStep();  // else serveControl() completes it
}

void Session::completeStep() {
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
  if (bus_ && s.step % dds_every_ == 0) bus_->publishSample(s.step, s);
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
    anchor_wall_ = nextTickBoundary(Clock::now());
    anchor_step_ = sim_.steps();
    if (link_ && link_->request_open) link_->requested_at = anchor_wall_;  // a pause does not count
  }
  if (isTerminal(state)) waiting_ = false;
  if (isTerminal(state)) commands_.discardQueued([&](const Command& c) { commandChanged(c); });
  emitEvent(stateEvent());
  if (link_ && link_->controller && !link_->controller->closed())
    link_->controller->pushEvent(std::make_shared<const std::string>(io::toText(stateEvent())));
  if (isTerminal(state))
    log::info("session_ended", {{"id", id_}, {"state", stateName(state)}, {"t", sim_.time()},
                                {"steps", sim_.steps()}, {"reason", reason}});
  if (bus_) {
    SessionEventInfo info{id_, ++event_seq_, sim_.time(), stateName(state),
                          std::string(scenario_->controllerName()), reason, ""};
    if (isTerminal(state)) info.metrics_json = io::toText(io::metricsToJson(metrics_.summary(), sim_.coordinateNames()));
    bus_->publishEvent(info);
    if (isTerminal(state)) bus_->end();
  }
  if (archive_) {
    archive_->stateChanged(id_, {stateName(state), reason, sim_.time(), sim_.steps(), unixNow()});
    if (isTerminal(state)) {
      archive_feed_->flush(true);  // a chunk still refused now becomes a gap
      // The final description carries the bus's counts: with a bus, settle() sends it once
      // they are final.
      if (bus_) run_end_pending_ = true;
      else archive_->runEnded(id_, finalDescription());
    }
  }
}

bool Session::settle() {
  if (settled_.load()) return true;
  std::lock_guard lock(mutex_);
  if (!isTerminal(state_.load()) || (bus_ && !bus_->drained())) return false;
  if (run_end_pending_) {
    archive_->runEnded(id_, finalDescription());
    run_end_pending_ = false;
    return false;  // recording until the archive has written it
  }
  if (archive_) {
    const json status = archive_->status(id_);
    if (!settledLocked(&status)) return false;
    if (status.value("state", "") == "complete") history_.release();
  }
  settled_.store(true);
  return true;
}

bool Session::settledLocked(const json* archive_status) const {
  if (!isTerminal(state_.load()) || run_end_pending_ || (bus_ && !bus_->drained())) return false;
  if (archive_status == nullptr) return true;
  const std::string state = archive_status->value("state", "");
  if (state == "recording") return false;
  // A gap still open is the backfill's to fill: the sample counts will change.
  if (state == "incomplete" && archive_status->contains("gaps")) {
    for (const json& gap : (*archive_status)["gaps"])
      if (gap.value("error", "").empty()) return false;
  }
  return true;
}

json Session::finalDescription() const {
  json j = describeLocked();
  j["settled"] = true;
  return j;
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
  if (scenario_->externalControl())
    throw Error(ErrorKind::kInvalidInput, "not_built_in",
                "session " + id_ + " runs an external controller: its gains are the controller's own", "gains");
  std::lock_guard lock(mutex_);
  requireLive("change gains");
  // Read under the lock: a patch names some gains and is applied to the gains after the
  // queued change (another client's patch may be queued), and whether the result is valid
  // (the laws' rules relate gains to each other) depends on those; only the lock holds them
  // still. The wire text was parsed by the front end, outside it.
  const control::ControllerGains gains = io::gainsFromJson(sim_.gainsAfterQueued(), patch, "gains", sim_.coordinateNames());
  sim_.queueGains(gains);
  return logCommand(CommandKind::kGains, {{"patch", patch}, {"gains", io::gainsToJson(gains)}}, false);
}

json Session::patchDisturbance(const json& terms) {
  // Read before the lock (it depends on nothing of the session's); its error is thrown
  // after the liveness check, as it always was, so an ended session still says so first.
  std::optional<sim::Disturbance> d;
  std::exception_ptr invalid;
  try {
    d = io::disturbanceFromJson(terms, "disturbance", sim_.coordinates(), sim_.coordinateNames());
  } catch (...) {
    invalid = std::current_exception();
  }
  json detail = d ? json{{"disturbance", io::disturbanceToJson(*d)}} : json();
  std::lock_guard lock(mutex_);
  requireLive("change the disturbance");
  if (invalid) std::rethrow_exception(invalid);
  sim_.queueDisturbance(*d);
  return logCommand(CommandKind::kDisturbance, std::move(detail), false);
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

json Session::currentStateEvent() const {
  std::lock_guard lock(mutex_);
  return stateEvent();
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
