// All sessions of a server: creation under the session limit, lookup by id, deletion, and
// server-wide statistics. Front ends (HTTP router, /api/ws protocol) call only this.
#pragma once

#include "server/engine/client_channel.hpp"
#include "server/engine/external_publisher.hpp"
#include "server/engine/session.hpp"
#include "server/engine/simulation_pool.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace amsim::engine {

struct EngineConfig {
  std::size_t max_sessions = 1000;  // stored sessions; the oldest ended one is evicted to make room
  ServerDefaults defaults;
  SessionLimits limits;
  PoolSettings pool;
};

class SessionManager {
 public:
  SessionManager(const EngineConfig& config, ExternalPublisher* publisher);
  ~SessionManager();

  // Throws ApiError: 400 for a bad body, 429 when the session limit is reached.
  std::shared_ptr<Session> create(const nlohmann::json& body);
  // Throws ApiError 404 for an unknown id.
  std::shared_ptr<Session> get(const std::string& id) const;
  void remove(const std::string& id);
  nlohmann::json list() const;
  // Makes a resumed session run again.
  void wake(const std::shared_ptr<Session>& session) { pool_.schedule(session); }

  nlohmann::json stats() const;
  nlohmann::json health() const;
  TelemetryCounters& telemetry() { return telemetry_; }
  const EngineConfig& config() const { return config_; }

  // Stops every session and the workers (server shutdown).
  void shutdown();

 private:
  std::string newId();

  EngineConfig config_;
  ExternalPublisher* publisher_;
  TelemetryCounters telemetry_;
  SimulationPool pool_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;
  std::vector<std::string> order_;  // ids in creation order
  std::uint64_t counter_ = 0;
  const std::chrono::steady_clock::time_point started_;
  mutable std::mutex rate_mutex_;
  mutable std::chrono::steady_clock::time_point rate_at_;
  mutable std::uint64_t rate_steps_ = 0;
  mutable double steps_per_second_ = 0.0;
};

}  // namespace amsim::engine
