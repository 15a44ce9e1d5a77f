// The session's side of an external control law: the control instant served (a command
// applied, waited for, timed out or replayed from the log), the request published to the
// attached controller (WebSocket channel or the ExternalPublisher's bus), and the commands
// and attachments that arrive from the front ends.
#include "server/engine/session.hpp"

#include "server/engine/control_request_writer.hpp"
#include "server/io/json_text.hpp"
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

}  // namespace

bool Session::serveControl(Clock::time_point& wait_until) {
  const std::uint64_t seq = sim_.steps();
  if (!link_) {  // replayed: the logged u at its step, else the last one held
    const auto& log = *options_.replay_controls;
    while (control_replay_next_ < log.size() && log[control_replay_next_].step < seq) ++control_replay_next_;
    std::uint64_t answered = seq;
    if (control_replay_next_ < log.size() && log[control_replay_next_].step == seq) {
      const VecN& logged = log[control_replay_next_].u;
      // A replay body is checked against the vehicle (run_options); a log from elsewhere
      // (an archive) of another length must not reach the plant.
      if (logged.size() != sim_.coordinates()) {
        char reason[160];
        std::snprintf(reason, sizeof reason, "the applied-control log's u at step %llu has %d values; the vehicle has %d coordinates",
                      static_cast<unsigned long long>(seq), static_cast<int>(logged.size()), sim_.coordinates());
        enterState(SessionState::kFailed, reason);
        return false;
      }
      replayed_u_ = logged;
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
    const VecN u = *link.answer;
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
      if (now - link.written_at >= kBusRequestRepeat) queueBusRequest(seq, now);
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
    queueBusRequest(seq, now);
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

void Session::queueBusRequest(std::uint64_t seq, Clock::time_point now) {
  ControlLink& link = *link_;
  bus_outbox_.push_back({seq, link.pending_t, link.pending_Ts, link.pending_input});
  link.written_at = now;
}

void Session::writeBusRequests(std::unique_lock<std::mutex>& lock) {
  std::unique_lock write(bus_write_mutex_);
  bus_writing_.swap(bus_outbox_);  // both keep their capacity: a request allocates nothing
  lock.unlock();
  for (const BusRequest& r : bus_writing_) publisher_->publishControlRequest(id_, r.seq, r.t, r.Ts, r.input);
  bus_writing_.clear();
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

void Session::applyExternal(const VecN& u, std::uint64_t answered_seq) {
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
  std::unique_lock lock(mutex_);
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
    queueBusRequest(link.awaited, Clock::now());
    writeBusRequests(lock);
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
    const int coordinates = sim_.coordinates();
    const std::vector<std::string>& names = sim_.coordinateNames();
    if (n != static_cast<std::size_t>(coordinates)) {
      std::string list;
      for (const std::string& name : names) list += (list.empty() ? "" : ", ") + name;
      reject(fieldError("u",
                        "u has " + std::to_string(n) + " value" + (n == 1 ? "" : "s") + "; the vehicle has " +
                            std::to_string(coordinates) + " coordinates (" + list + "): one number per coordinate",
                        "invalid_length"));
    }
    VecN v(coordinates);  // inline storage: no allocation
    for (int i = 0; i < coordinates; ++i) {
      if (!std::isfinite(u[i]))
        reject(rangeError("u." + std::to_string(i),
                          "u[" + std::to_string(i) + "] (" + names[static_cast<std::size_t>(i)] + ") must be a finite number"));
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
  if (!command.is_object())
    throw fieldError("", "a control command is an object {\"seq\": k, \"u\": [one number per coordinate]}", "invalid_type");
  if (!command.contains("seq") || !command["seq"].is_number_unsigned())
    throw fieldError("seq", "seq must be the non-negative integer of the request answered", "invalid_type");
  if (!command.contains("u") || !command["u"].is_array())
    throw fieldError("u", "u must be an array of numbers, one per coordinate", "invalid_type");
  const json& u = command["u"];
  // acceptControl refuses any length but the vehicle's before it reads a value.
  double values[kMaxCoordinates] = {};
  const std::size_t n = std::min<std::size_t>(u.size(), kMaxCoordinates);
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

}  // namespace amsim::engine
