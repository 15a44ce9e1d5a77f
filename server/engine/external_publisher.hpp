// Where sessions hand samples and lifecycle events to an external bus (DDS),
// without the engine depending on it. serve_command adapts dds::DdsBridge to this; with
// --no-dds there is none. Implementations must be thread-safe and never block.
#pragma once

#include "sim/sample.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>

namespace amsim::engine {

struct SessionEventInfo {
  std::string session_id;
  std::uint64_t seq = 0;
  double t = 0.0;
  std::string state, controller, message;
  std::string metrics_json;  // "" unless the run ended
};

class ExternalPublisher {
 public:
  virtual ~ExternalPublisher() = default;
  // seq is the sample's step number (unique and increasing within a session).
  virtual bool publishSample(const std::string& session_id, std::uint64_t seq,
                             const sim::Sample& sample) = 0;
  virtual bool publishEvent(const SessionEventInfo& event) = 0;
  // What was published for a session, as JSON for GET /api/sessions/{id} ("dds").
  virtual nlohmann::json counters(const std::string& session_id) const = 0;
  // The session was deleted: drop what is kept for it.
  virtual void forgetSession(const std::string& session_id) = 0;
};

}  // namespace amsim::engine
