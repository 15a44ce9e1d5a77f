// All sessions of a server: creation under the session limit, lookup by id, deletion, and
// server-wide statistics. Front ends (the HTTP router, the /api/ws protocol) call only this.
#pragma once

#include "server/engine/client_channel.hpp"
#include "server/engine/external_publisher.hpp"
#include "server/engine/run_archive.hpp"
#include "server/engine/session.hpp"
#include "server/engine/session_list.hpp"
#include "server/engine/simulation_pool.hpp"
#include "server/engine/study_service.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace amsim::engine {

struct EngineConfig {
  std::size_t max_sessions = 1000;  // stored sessions; the oldest ended one is evicted to make room
  ServerDefaults defaults;
  SessionLimits limits;
  PoolSettings pool;
  StudyLimits studies;
};

class SessionManager {
 public:
  // Both may be null (no DDS, no archive); they must outlive the manager.
  SessionManager(const EngineConfig& config, ExternalPublisher* publisher, RunArchive* archive = nullptr);
  ~SessionManager();

  // Throws amsim::Error: kInvalidInput for a bad body, kLimitReached when the session limit
  // is reached.
  // `study` ({"id", "run"}) tags a session started from a study's run (its description
  // carries it); null for others.
  std::shared_ptr<Session> create(const nlohmann::json& body, const nlohmann::json& study = nullptr);
  // A live session (one of this process). Throws amsim::Error kNotFound for an unknown id
  // and kConflict for a run that exists only in the archive (it has ended; it cannot be
  // controlled).
  std::shared_ptr<Session> get(const std::string& id) const;
  // The sessions of this process, oldest first.
  std::vector<std::shared_ptr<Session>> live() const;
  // Deletes a session from memory and from the archive; kNotFound if neither has it.
  void remove(const std::string& id);
  // Sessions of this process and archived runs, oldest first; archived ones carry
  // "archived": true. A live session that is also archived is listed once, from memory.
  nlohmann::json list() const;
  // The page of that listing a query picks: {"sessions": [...], "total": matching count,
  // "next_cursor": cursor of the next page or null}.
  nlohmann::json list(const SessionListQuery& query) const;
  // Reading a run, live or archived (kNotFound if unknown).
  nlohmann::json describe(const std::string& id) const;
  nlohmann::json commandLog(const std::string& id) const;
  io::SampleSet samples(const std::string& id, const SampleQuery& query) const;
  // {"run": describe, "commands": [...], "samples": [...]}: everything stored of a run.
  nlohmann::json exportRun(const std::string& id) const;
  // Starts a new session from a run's scenario, run options and command log. `overrides`
  // may set mode, rate, stream_hz, dds_hz, history_hz, archive_hz. Errors as create() and get()..
  std::shared_ptr<Session> replay(const std::string& id, const nlohmann::json& overrides);

  // External control over the bus (DDS): a command for session `id` (unknown or ended
  // sessions and rejected commands are dropped here; the session counts and reports what
  // it rejects or ignores), and a change of the bus's controllers, passed to every live
  // session (Session::busControllersChanged). Never throw.
  void busControlCommand(const std::string& id, std::uint64_t seq, const double* u, std::size_t n) noexcept;
  void busControllersChanged(bool matched, bool joined) noexcept;

  nlohmann::json stats() const;
  // Real-time lateness of every real-time session in memory, merged.
  LatenessHistogram lateness() const;
  // External controllers' round trips (request published -> command applied), all sessions.
  LatenessHistogram controlRoundTrip() const;
  RunArchive* archive() const { return archive_; }
  // The server's studies; they run on this manager's workers.
  StudyService& studies() { return *studies_; }
  nlohmann::json health() const;
  TelemetryCounters& telemetry() { return telemetry_; }
  const EngineConfig& config() const { return config_; }

  // Stops every session and the workers (server shutdown).
  void shutdown();

 private:
  std::string newId();
  std::shared_ptr<Session> findLive(const std::string& id) const;  // null if not in memory
  // Settles ended sessions (Session::settle) every kHousekeepingInterval until shutdown.
  void housekeepingLoop();

  EngineConfig config_;
  ExternalPublisher* publisher_;
  RunArchive* archive_;
  TelemetryCounters telemetry_;
  SimulationPool pool_;
  // After pool_, so it is destroyed first; shutdown() stops the pool (and the slots that
  // refer to it) before.
  std::unique_ptr<StudyService> studies_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;
  std::vector<std::string> order_;  // ids in creation order
  std::uint64_t counter_ = 0;
  std::uint64_t sessions_dropped_ = 0;  // under mutex_: evicted or deleted, for the heap trim
  const std::chrono::steady_clock::time_point started_;
  std::mutex housekeeping_mutex_;
  std::condition_variable housekeeping_cv_;
  bool housekeeping_stop_ = false;
  std::thread housekeeping_;  // last member started, first stopped (shutdown)
  mutable std::mutex rate_mutex_;
  mutable std::chrono::steady_clock::time_point rate_at_;
  mutable std::uint64_t rate_steps_ = 0;
  mutable double steps_per_second_ = 0.0;
};

}  // namespace amsim::engine
