#include "server/engine/session.hpp"

#include "server/engine/control_request_writer.hpp"
#include "server/engine/frame_writer.hpp"
#include "server/engine/run_record.hpp"
#include "server/io/json_text.hpp"
#include "server/io/result_json.hpp"
#include "server/io/scenario_json.hpp"
#include "server/log/log.hpp"
#include "sim/convergence.hpp"
#include "sim/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace amsim::engine {

using nlohmann::json;

namespace {

// How often a lockstep session waiting on a DDS controller writes its pending request again.
constexpr std::chrono::seconds kBusRequestRepeat{1};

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
      history_(limits.history_capacity, decimationSteps(options_.history_hz, scenario_->dt)),
      bus_(publisher ? publisher->openSession(id_) : nullptr) {
  anchor_wall_ = nextTickBoundary(Clock::now());
  if (scenario_->externalControl()) {
    if (!options_.replay_controls) {
      link_.emplace(*scenario_->controller.external);
      if (onBus() && publisher_->controllerMatched()) {
        link_->dds_matched = true;
        ++link_->counters.connects;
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
  steps_done = 0;
  std::lock_guard lock(mutex_);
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
    if (isTerminal(state)) info.metrics_json = io::toText(io::metricsToJson(metrics_.summary()));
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

// ------------------------------------------------------------------ external control

bool Session::serveControl(Clock::time_point& wait_until) {
  const std::uint64_t seq = sim_.steps();
  if (!link_) {  // replayed: the logged u at its step, else the last one held
    const auto& log = *options_.replay_controls;
    while (control_replay_next_ < log.size() && log[control_replay_next_].step < seq) ++control_replay_next_;
    std::uint64_t answered = seq;
    if (control_replay_next_ < log.size() && log[control_replay_next_].step == seq) {
      replayed_u_ = log[control_replay_next_].u;
      answered = log[control_replay_next_].seq;
      ++control_replay_next_;
    }
    applyExternal(replayed_u_, answered);
    return true;
  }
  ControlLink& link = *link_;
  const auto now = Clock::now();
  if (!link.request_open || link.awaited != seq) publishRequest(seq, now);

  if (link.settings.sync == sim::ControlSync::kLatest) {
    applyExternal(link.have_latest ? link.latest_u : link.last_u, link.have_latest ? link.latest_seq : seq);
    return true;
  }
  if (link.answer) {
    link.round_trip.add(std::chrono::duration<double>(now - link.requested_at).count());
    const Vec8 u = *link.answer;
    link.answer.reset();
    link.request_open = false;
    if (waiting_) {
      waiting_ = false;
      anchor_wall_ = now;  // sim time stood still while it waited
      anchor_step_ = seq;
    }
    applyExternal(u, seq);
    return true;
  }
  const auto deadline = link.requested_at + std::chrono::duration_cast<Clock::duration>(
                                                std::chrono::duration<double>(link.settings.timeout));
  if (now < deadline) {
    waiting_ = true;
    wait_until = deadline;
    if (onBus()) {
      // Written again while it waits: a VOLATILE DDS reader (Cyclone DDS's at least) drops
      // what was written before it had itself matched the writer, which can be after the
      // server matched it and re-published (busControllersChanged).
      if (now - link.written_at >= kBusRequestRepeat) {
        publisher_->publishControlRequest(id_, seq, link.pending_t, link.pending_Ts, link.pending_input);
        link.written_at = now;
      }
      wait_until = std::min(deadline, link.written_at + kBusRequestRepeat);
    }
    return false;
  }
  ++link.counters.timeouts;
  waiting_ = false;
  char reason[200];
  std::snprintf(reason, sizeof reason, "no control command for seq %llu within %g s (controller.external.timeout)",
                static_cast<unsigned long long>(seq), link.settings.timeout);
  emitEvent({{"type", "control_timeout"}, {"session", id_}, {"seq", seq}, {"t", sim_.time()},
             {"action", link.settings.on_timeout == sim::ControlTimeoutAction::kHold ? "hold" : "stop"}});
  if (link.settings.on_timeout == sim::ControlTimeoutAction::kStop) {
    enterState(SessionState::kFailed, reason);
    return false;
  }
  link.request_open = false;
  anchor_wall_ = now;
  anchor_step_ = seq;
  const std::uint64_t held_from = applied_.empty() ? seq : applied_.back().seq;
  applyExternal(link.last_u, held_from);
  return true;
}

void Session::publishRequest(std::uint64_t seq, Clock::time_point now) {
  ControlLink& link = *link_;
  // Latest mode: the previous instant's command should have come by now.
  if (link.settings.sync == sim::ControlSync::kLatest && link.request_open &&
      !(link.have_latest && link.latest_seq >= link.awaited))
    ++link.counters.late;
  link.awaited = seq;
  link.request_open = true;
  link.requested_at = now;
  link.answer.reset();
  ++link.counters.requests;
  // Kept for a DDS reader that joins later (busControllersChanged) and for a WebSocket
  // controller that (re)connects asking for another format (attachController).
  link.pending_t = sim_.time();
  link.pending_Ts = sim_.controlPeriod();
  link.pending_input = sim_.controlRequest();
  if (onBus()) {
    publisher_->publishControlRequest(id_, seq, link.pending_t, link.pending_Ts, link.pending_input);
    link.written_at = now;
    return;
  }
  renderPendingRequest();
  if (link.controller && !link.controller->closed()) {
    // Lockstep requests are never dropped; in latest mode a slow controller loses old ones.
    const bool binary = link.controller_format.encoding == ControlEncoding::kBinary;
    if (link.settings.sync == sim::ControlSync::kLockstep) link.controller->pushEvent(link.pending_request, binary);
    else link.controller->pushTelemetry(link.pending_request, binary);
  }
}

void Session::renderPendingRequest() {
  ControlLink& link = *link_;
  link.pending_request.reset();  // replaced: its buffer is free once the client has written it
  std::shared_ptr<std::string> buffer;
  for (auto& candidate : link.request_buffers) {
    if (!candidate) candidate = std::make_shared<std::string>();  // the first instants only
    if (candidate.use_count() == 1) {  // only this array holds it: no queue, no socket
      buffer = candidate;
      break;
    }
  }
  // Every buffer still queued (a controller that reads slowly): a fresh one, this once.
  if (!buffer) buffer = std::make_shared<std::string>();
  buffer->clear();  // keeps its capacity
  writeControlRequest(*buffer, link.controller_format, id_, link.awaited, link.pending_t, link.pending_Ts,
                      link.pending_input);
  link.pending_request = std::move(buffer);
}

void Session::applyExternal(const Vec8& u, std::uint64_t answered_seq) {
  if (link_) link_->last_u = u;
  applied_.push_back({sim_.steps(), answered_seq, u});
  if (archive_feed_) archive_feed_->recordControl(applied_.back());
  if (!sim_.applyControl(u)) {
    enterState(SessionState::kDiverged, sim_.divergenceReason());
    return;
  }
  completeStep();
}

void Session::attachController(const std::shared_ptr<ClientChannel>& channel, const ControlRequestFormat& format) {
  std::lock_guard lock(mutex_);
  if (!link_)
    throw Error(ErrorKind::kInvalidInput, "not_external",
                "session " + id_ + (options_.replay_controls ? " replays its controls from a log"
                                                             : " runs the built-in " + std::string(scenario_->controllerName()) + " law") +
                    ": it takes no external controller",
                "");
  requireLive("attach a controller");
  if (link_->settings.transport != sim::ControlTransport::kWebSocket)
    throw Error(ErrorKind::kInvalidInput, "wrong_transport",
                "session " + id_ + " takes its controller over DDS (controller.external.transport)", "");
  if (link_->connected())
    throw Error(ErrorKind::kConflict, "controller_connected",
                "session " + id_ + " already has a controller connected (one per session)", "");
  link_->controller = channel;
  link_->controller_format = format;
  ++link_->counters.connects;
  channel->pushEvent(std::make_shared<const std::string>(io::toText(stateEvent())));
  if (link_->request_open) {
    renderPendingRequest();  // in this controller's format, which may not be the last one's
    channel->pushEvent(link_->pending_request, format.encoding == ControlEncoding::kBinary);
  }
  emitEvent({{"type", "controller"}, {"session", id_}, {"connected", true}});
}

bool Session::onBus() const {
  return link_ && publisher_ && link_->settings.transport == sim::ControlTransport::kDds;
}

void Session::busControllersChanged(bool matched, bool joined) {
  std::lock_guard lock(mutex_);
  if (!onBus() || isTerminal(state_.load())) return;
  ControlLink& link = *link_;
  if (matched != link.dds_matched) {
    link.dds_matched = matched;
    if (matched) ++link.counters.connects;
    emitEvent({{"type", "controller"}, {"session", id_}, {"connected", matched}});
  }
  // A reader that joined may have missed the pending request (depending on its durability
  // and on which side discovered the other first): write it again. A reader that had it
  // gets the same seq twice; its second answer is ignored.
  if (matched && joined && link.request_open) {
    publisher_->publishControlRequest(id_, link.awaited, link.pending_t, link.pending_Ts, link.pending_input);
    link.written_at = Clock::now();
  }
}

void Session::detachController(std::uint64_t channel_id) {
  std::lock_guard lock(mutex_);
  if (!link_ || !link_->controller || link_->controller->id() != channel_id) return;
  link_->controller.reset();
  emitEvent({{"type", "controller"}, {"session", id_}, {"connected", false}});
}

Session::ControlAnswer Session::acceptControl(std::uint64_t seq, const double* u, std::size_t n) {
  bool wake = false;
  {
    std::lock_guard lock(mutex_);
    if (!link_)
      throw Error(ErrorKind::kInvalidInput, "not_external", "session " + id_ + " takes no external controller", "");
    requireLive("apply a control command");
    ControlLink& link = *link_;
    auto reject = [&](Error error) {
      ++link.counters.rejected;
      emitEvent({{"type", "control_rejected"}, {"session", id_}, {"seq", seq}, {"error", error.what()}});
      throw error;
    };
    if (n != static_cast<std::size_t>(kDof))
      reject(fieldError("u", "u must be an array of 8 numbers (one per coordinate), got " + std::to_string(n), "invalid_length"));
    Vec8 v;
    for (int i = 0; i < kDof; ++i) {
      if (!std::isfinite(u[i]))
        reject(rangeError("u." + std::to_string(i), "u[" + std::to_string(i) + "] (" + std::string(kCoordinateNames[i]) +
                                                         ") must be a finite number"));
      v[i] = u[i];
    }
    const bool latest = link.settings.sync == sim::ControlSync::kLatest;
    const bool awaited = latest ? link.request_open && seq <= link.awaited && !(link.have_latest && seq <= link.latest_seq)
                                : link.request_open && seq == link.awaited && !link.answer;
    if (!awaited) {
      ++link.counters.ignored;
      ControlAnswer ignored;
      if (link.request_open) ignored.awaited = link.awaited;
      return ignored;
    }
    ++link.counters.commands;
    if (latest) {
      if (seq == link.awaited)
        link.round_trip.add(std::chrono::duration<double>(Clock::now() - link.requested_at).count());
      link.latest_u = v;
      link.latest_seq = seq;
      link.have_latest = true;
    } else {
      link.answer = v;
      wake = waiting_;
    }
  }
  // Outside the lock: the pool may hand the session to a worker at once.
  if (wake && scheduler_) scheduler_->wake(shared_from_this());
  return {true, std::nullopt};
}

json Session::controlAnswerJson(const ControlAnswer& answer, std::uint64_t seq) {
  if (answer.accepted) return {{"accepted", true}, {"seq", seq}};
  return {{"accepted", false},
          {"awaited", answer.awaited ? json(*answer.awaited) : json(nullptr)},
          {"reason", "seq " + std::to_string(seq) + " is not the awaited seq"}};
}

json Session::submitControl(std::uint64_t seq, const double* u, std::size_t n) {
  return controlAnswerJson(acceptControl(seq, u, n), seq);
}

json Session::submitControl(const json& command) {
  if (!command.is_object()) throw fieldError("", "a control command is an object {\"seq\": k, \"u\": [8]}", "invalid_type");
  if (!command.contains("seq") || !command["seq"].is_number_unsigned())
    throw fieldError("seq", "seq must be the non-negative integer of the request answered", "invalid_type");
  if (!command.contains("u") || !command["u"].is_array())
    throw fieldError("u", "u must be an array of 8 numbers", "invalid_type");
  const json& u = command["u"];
  double values[kDof + 1] = {};
  const std::size_t n = std::min<std::size_t>(u.size(), kDof + 1);
  for (std::size_t i = 0; i < n; ++i) {
    // JSON has no NaN: null (how NaN prints) or a non-number counts as not finite.
    values[i] = u[i].is_number() ? u[i].get<double>() : std::numeric_limits<double>::quiet_NaN();
  }
  return submitControl(command["seq"].get<std::uint64_t>(), values, u.size());
}

json Session::controllerLink() const {
  std::lock_guard lock(mutex_);
  return controllerLinkLocked();
}

LatenessHistogram Session::controlRoundTrip() const {
  std::lock_guard lock(mutex_);
  return link_ ? link_->round_trip : LatenessHistogram{};
}

json Session::controllerLinkLocked() const {
  if (link_) return link_->toJson(waiting_, applied_.size());
  if (options_.replay_controls)
    return {{"transport", "replay"}, {"connected", false}, {"replayed_controls", options_.replay_controls->size()},
            {"applied", applied_.size()}};
  return nullptr;
}

LatenessHistogram Session::lateness() const {
  std::lock_guard lock(mutex_);
  return lateness_;
}

}  // namespace amsim::engine
