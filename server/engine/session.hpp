// One simulation session: a scenario, its Simulation and online metrics, the command log,
// a bounded sample history and the telemetry subscribers. The simulation is advanced only
// by a worker of the SimulationPool (runBatch); every other method may be called from any
// thread and takes the session's lock for a short, bounded time (never across I/O).
#pragma once

#include "server/engine/archive_feed.hpp"
#include "server/engine/client_channel.hpp"
#include "server/engine/command_log.hpp"
#include "server/engine/control_link.hpp"
#include "server/engine/external_publisher.hpp"
#include "server/engine/frame_encoder.hpp"
#include "server/engine/lateness_histogram.hpp"
#include "server/engine/run_archive.hpp"
#include "server/engine/run_options.hpp"
#include "server/engine/sample_history.hpp"
#include "server/engine/sample_query.hpp"
#include "sim/metrics.hpp"
#include "sim/simulation.hpp"

#include <nlohmann/json.hpp>

#include <atomic>
#include <limits>
#include <chrono>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace amsim::engine {

enum class SessionState { kRunning, kPaused, kFinished, kStopped, kDiverged, kFailed };
const char* stateName(SessionState state);
inline bool isTerminal(SessionState s) {
  return s != SessionState::kRunning && s != SessionState::kPaused;
}

struct SessionLimits {
  std::size_t history_capacity = 10000;  // retained samples (ring buffer)
  double tick = 1e-3;                    // s of wall time between real-time batches (at least)
};

class Session;

// Whatever advances sessions (the SimulationPool): a session that becomes runnable again
// (resume) hands itself back, so no front end has to remember to.
class SessionScheduler {
 public:
  virtual ~SessionScheduler() = default;
  virtual void schedule(const std::shared_ptr<Session>& session) = 0;
  // Runs a session now even if it is queued for later (a lockstep session whose command
  // just arrived is queued at its timeout).
  virtual void wake(const std::shared_ptr<Session>& session) = 0;
};

class Session : public std::enable_shared_from_this<Session> {
 public:
  using Clock = std::chrono::steady_clock;

  // Throws amsim::Error (kInvalidInput, path under "scenario") when the scenario cannot be
  // simulated.
  Session(std::string id, SessionSpec spec, const SessionLimits& limits,
          ExternalPublisher* publisher, RunArchive* archive = nullptr,
          SessionScheduler* scheduler = nullptr);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  const std::string& id() const { return id_; }
  RunMode mode() const { return options_.mode; }
  SessionState state() const { return state_.load(); }
  bool runnable() const { return state() == SessionState::kRunning; }
  double createdAt() const { return created_unix_; }

  // Worker side: advances for at most `budget` of wall time. Returns when the session
  // wants to run again (time_point::min() = as soon as the fair share allows), or
  // nullopt when it is not runnable. `steps_done` receives the steps advanced.
  std::optional<Clock::time_point> runBatch(Clock::duration budget, std::uint64_t& steps_done);

  // Control side. Each throws amsim::Error (kConflict when the session has ended,
  // kInvalidInput on bad input).
  nlohmann::json describe() const;
  nlohmann::json brief() const;
  nlohmann::json patchGains(const nlohmann::json& patch);
  nlohmann::json patchDisturbance(const nlohmann::json& terms);
  nlohmann::json pause();
  nlohmann::json resume();
  nlohmann::json stop();
  nlohmann::json commandLog() const;
  // What POST /api/sessions needs to run this session again from its command log:
  // {"scenario", "mode", "rate", "stream_hz", "dds_hz", "history_hz", "archive_hz", "replay"}.
  nlohmann::json replayBody() const;
  io::SampleSet samples(const SampleQuery& query) const;

  // Telemetry: every `hz` (0 = the session's stream_hz) a sample frame; events always.
  // The subscriber first receives a "state" event with the current state. With an
  // encoder, the encoder turns samples and events into the subscriber's frames.
  void subscribe(const std::shared_ptr<ClientChannel>& channel, double hz,
                 std::shared_ptr<FrameEncoder> encoder = nullptr);
  void unsubscribe(std::uint64_t channel_id);
  std::size_t subscriberCount() const;

  LatenessHistogram lateness() const;

  // After the run has ended: once the bus has written everything the session published,
  // sends the archive the final description (with final counts) and, once the archive holds
  // the run whole, frees the sample history (the archive serves the samples). True when
  // nothing is left to do. Called periodically by the SessionManager; cheap when settled.
  bool settle();
  bool settled() const { return settled_.load(); }

  // The scenario as validated (immutable: shared read-only).
  const sim::Scenario& scenario() const { return *scenario_; }
  // The gains the next sample will use (the queued change if one is pending).
  control::ControllerGains gains() const;
  double simTime() const;
  // {"type": "state", ...} as subscribers get it on every state change: what a client
  // that starts listening to events late is told first.
  nlohmann::json currentStateEvent() const;
  // External control law (scenario.controller.type = "external"). Each throws amsim::Error:
  // kInvalidInput "not_external" when the session runs a built-in law.
  bool externalControl() const { return scenario_->externalControl(); }
  // The WebSocket controller's channel receives the control requests (written as `format`
  // asks: encoding, fields, link) and the session's state events; the pending request is
  // sent at once. kConflict "controller_connected" when another controller is attached,
  // "session_ended" when the run is over.
  void attachController(const std::shared_ptr<ClientChannel>& channel, const ControlRequestFormat& format = {});
  void detachController(std::uint64_t channel_id);
  // Transport "dds": the readers of the control requests on the bus changed (`matched`: any
  // is matched now; `joined`: a new one came, so the pending request is published again).
  // controller_link.connected follows `matched`. Ignored by other sessions.
  void busControllersChanged(bool matched, bool joined);
  // What became of a command: accepted, or ignored for a seq that is not awaited (then the
  // awaited one, if a request is open).
  struct ControlAnswer {
    bool accepted = false;
    std::optional<std::uint64_t> awaited;
  };
  // A command answering request `seq`, allocating nothing when it is accepted or ignored (the
  // binary command path). A u that is not 8 finite numbers throws kInvalidInput
  // ("invalid_length", "out_of_range", path "u...") and counts as no answer.
  ControlAnswer acceptControl(std::uint64_t seq, const double* u, std::size_t n);
  // The same as JSON: {"accepted": true, "seq"} or {"accepted": false, "reason", "awaited"}.
  nlohmann::json submitControl(std::uint64_t seq, const double* u, std::size_t n);
  static nlohmann::json controlAnswerJson(const ControlAnswer& answer, std::uint64_t seq);
  // The same from a JSON command {"seq": k, "u": [8]} (the WebSocket "control" op).
  nlohmann::json submitControl(const nlohmann::json& command);
  // controller_link as in the description; null for a built-in law.
  nlohmann::json controllerLink() const;
  LatenessHistogram controlRoundTrip() const;  // empty for a built-in law

 private:
  struct Subscriber {
    std::shared_ptr<ClientChannel> channel;
    std::shared_ptr<FrameEncoder> encoder;  // null: the stream's JSON frames
    std::uint64_t every;      // steps between frames
    std::uint64_t next_step;  // next step to send
  };

  // A control request for the bus (transport "dds"), decided under mutex_ and written after
  // it is released (writeBusRequests).
  struct BusRequest {
    std::uint64_t seq;
    double t, Ts;
    control::ControlInput input;
  };

  // All below run with mutex_ held.
  std::optional<Clock::time_point> runBatchLocked(Clock::duration budget, std::uint64_t& steps_done);
  // Queues the pending request (seq `seq`) for the bus; written by writeBusRequests.
  void queueBusRequest(std::uint64_t seq, Clock::time_point now);
  // Writes the queued bus requests in the order they were decided: takes bus_write_mutex_
  // before `lock` (on mutex_) is released, so writes decided later (another thread's) wait
  // for these. Leaves `lock` released.
  void writeBusRequests(std::unique_lock<std::mutex>& lock);
  void stepOnce();
  void startConvergenceCheck();
  void completeStep();
  // At an instant awaiting its u: applies it (true) or must wait until `wait_until`
  // (false; also false when the session ended on a timeout).
  bool serveControl(Clock::time_point& wait_until);
  void publishRequest(std::uint64_t seq, Clock::time_point now);
  // The pending request in the attached controller's format (pending_request).
  void renderPendingRequest();
  bool onBus() const;  // an external law whose controller is on the ExternalPublisher (DDS)
  void applyExternal(const VecN& u, std::uint64_t answered_seq);
  nlohmann::json controllerLinkLocked() const;
  nlohmann::json appliedControlsJson() const;
  void record(const sim::Sample& sample);
  void fanOut(const sim::Sample& sample);
  void markApplied(CommandKind kind);
  void enterState(SessionState state, const std::string& reason);
  void emitEvent(const nlohmann::json& event);
  void deliverEvent(Subscriber& sub, const nlohmann::json& event, const Frame& text);
  nlohmann::json briefLocked() const;
  nlohmann::json describeLocked() const;
  // The description the archive keeps of the ended run (its counts final).
  nlohmann::json finalDescription() const;
  bool settledLocked(const nlohmann::json* archive_status) const;
  nlohmann::json stateEvent() const;
  nlohmann::json latenessJson() const;
  // Logs a command (and records it in the archive); returns its JSON form.
  nlohmann::json logCommand(CommandKind kind, nlohmann::json detail, bool immediate);
  void commandChanged(const Command& c);
  void requireLive(const char* what) const;
  Clock::time_point dueOf(std::uint64_t step) const;

  const std::string id_;
  const std::unique_ptr<sim::Scenario> scenario_;
  const RunOptions options_;
  const SessionLimits limits_;
  ExternalPublisher* const publisher_;
  RunArchive* const archive_;
  SessionScheduler* const scheduler_;
  const double created_unix_;
  const std::uint64_t total_steps_;  // 0 = until stopped
  const std::uint64_t dds_every_;
  const std::uint64_t steps_per_tick_;
  // Real-time sessions start (and resume) on a tick boundary of the steady clock, so that
  // sessions with the same tick have their batches due at the same instants: a worker
  // that wakes runs every due one, instead of waking once per session.
  const Clock::duration tick_;
  Clock::time_point nextTickBoundary(Clock::time_point t) const;

  mutable std::mutex mutex_;
  sim::Simulation sim_;
  sim::MetricsAccumulator metrics_;
  // The vehicle as clients draw and label it (docs/api.md, "Vehicle description").
  const nlohmann::json vehicle_;
  std::atomic<SessionState> state_{SessionState::kRunning};
  std::string reason_;
  SampleHistory history_;
  std::vector<Subscriber> subscribers_;
  CommandLog commands_;
  std::uint64_t event_seq_ = 0;
  std::size_t replay_next_ = 0;
  Clock::time_point anchor_wall_;
  std::uint64_t anchor_step_ = 0;
  LatenessHistogram lateness_;
  std::optional<ArchiveFeed> archive_feed_;  // when there is an archive
  std::unique_ptr<BusSession> bus_;           // when there is an ExternalPublisher
  bool run_end_pending_ = false;  // ended; the archive's final description waits for the bus
  std::atomic<bool> settled_{false};
  std::optional<ControlLink> link_;           // external law, unless replayed
  std::vector<AppliedControl> applied_;       // external law: every applied u
  std::size_t control_replay_next_ = 0;
  VecN replayed_u_ = VecN::Zero(sim_.coordinates());  // held until the log's first u
  bool waiting_ = false;  // lockstep: the awaited instant's command has not come yet
  std::vector<BusRequest> bus_outbox_;  // under mutex_: decided, not yet written
  // Held while bus requests are written, outside mutex_ (a DDS write must not hold up the
  // front ends' calls, nor the command that answers it); taken while mutex_ is still held,
  // so the requests reach the bus in the order they were decided.
  std::mutex bus_write_mutex_;
  std::vector<BusRequest> bus_writing_;  // under bus_write_mutex_

  // The convergence check (RunOptions::convergence): its table once done, or why not.
  std::optional<nlohmann::json> convergence_;
  std::atomic<bool> convergence_cancelled_{false};
  // Last: joined (in ~Session) before the members it reads go away. A std::thread, not a
  // jthread: clang's C++20 with this libstdc++ (the fuzz build) has no std::jthread.
  std::thread convergence_worker_;
};

}  // namespace amsim::engine
