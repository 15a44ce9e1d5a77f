// One simulation session: a scenario, its Simulation and online metrics, the command log,
// a bounded sample history and the telemetry subscribers. The simulation is advanced only
// by a worker of the SimulationPool (runBatch); every other method may be called from any
// thread and takes the session's lock for a short, bounded time (never across I/O).
#pragma once

#include "server/engine/client_channel.hpp"
#include "server/engine/external_publisher.hpp"
#include "server/engine/lateness_histogram.hpp"
#include "server/engine/run_archive.hpp"
#include "server/engine/run_options.hpp"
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

// The fields of a description that GET /api/sessions lists (brief); archived runs are
// listed with the same fields taken from their stored description.
inline constexpr const char* kBriefFields[] = {"id",    "state",    "controller", "scenario_name",
                                               "mode",  "rate",     "t",          "steps",
                                               "duration", "lateness", "created_at", "reason",
                                               "replay_of"};

class Session {
 public:
  using Clock = std::chrono::steady_clock;

  // Throws ApiError (400) when the scenario cannot be simulated.
  Session(std::string id, SessionSpec spec, const SessionLimits& limits,
          ExternalPublisher* publisher, RunArchive* archive = nullptr);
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

  // Control side. Each throws ApiError (409 when the session has ended, 400 on bad input).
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
  std::string samples(const SampleQuery& query) const;

  // Telemetry: every `hz` (0 = the session's stream_hz) a sample frame; events always.
  // The subscriber first receives a "state" event with the current state.
  void subscribe(const std::shared_ptr<ClientChannel>& channel, double hz);
  void unsubscribe(std::uint64_t channel_id);
  std::size_t subscriberCount() const;

  LatenessHistogram lateness() const;

 private:
  struct Subscriber {
    std::shared_ptr<ClientChannel> channel;
    std::uint64_t every;      // steps between frames
    std::uint64_t next_step;  // next step to send
  };
  struct Command {
    std::uint64_t seq;
    std::string kind;  // gains | disturbance | pause | resume | stop
    double requested_t;
    std::string status;  // queued | applied | discarded
    double t;            // sim time it took effect at (or will, while queued)
    std::uint64_t step;
    nlohmann::json detail;  // patch + resulting gains, or the disturbance terms
  };

  // All below run with mutex_ held.
  void stepOnce();
  void record(const sim::Sample& sample);
  void fanOut(const sim::Sample& sample);
  void markApplied(const std::string& kind);
  void enterState(SessionState state, const std::string& reason);
  void emitEvent(const nlohmann::json& event);
  void flushArchiveChunk();
  nlohmann::json briefLocked() const;
  nlohmann::json describeLocked() const;
  nlohmann::json stateEvent() const;
  nlohmann::json commandJson(const Command& c) const;
  nlohmann::json latenessJson() const;
  Command& logCommand(const std::string& kind, nlohmann::json detail, bool immediate);
  void requireLive(const char* what) const;
  Clock::time_point dueOf(std::uint64_t step) const;

  const std::string id_;
  const std::unique_ptr<sim::Scenario> scenario_;
  const RunOptions options_;
  const SessionLimits limits_;
  ExternalPublisher* const publisher_;
  RunArchive* const archive_;
  const double created_unix_;
  const std::uint64_t total_steps_;  // 0 = until stopped
  const std::uint64_t history_every_;
  const std::uint64_t dds_every_;
  const std::uint64_t archive_every_;
  const std::uint64_t steps_per_tick_;

  mutable std::mutex mutex_;
  sim::Simulation sim_;
  sim::MetricsAccumulator metrics_;
  std::atomic<SessionState> state_{SessionState::kRunning};
  std::string reason_;
  std::vector<sim::Sample> history_;  // ring buffer, capacity limits_.history_capacity
  std::size_t history_head_ = 0;      // index of the oldest sample once full
  std::uint64_t history_recorded_ = 0;
  std::vector<Subscriber> subscribers_;
  std::vector<Command> commands_;
  std::uint64_t event_seq_ = 0;
  std::size_t replay_next_ = 0;
  Clock::time_point anchor_wall_;
  std::uint64_t anchor_step_ = 0;
  LatenessHistogram lateness_;
  // Samples waiting to go to the archive: handed over when full or every
  // kArchiveFlushInterval of wall time, so a killed process loses at most about that much.
  std::vector<sim::Sample> archive_chunk_;
  Clock::time_point archive_flushed_at_;
  std::uint64_t archive_samples_dropped_ = 0;
};

}  // namespace amsim::engine
