// Where sessions hand samples, lifecycle events and (external control over DDS) control
// requests to an external bus, without the engine depending on it. serve_command adapts
// dds::DdsBridge to this; with --no-dds there is none. Implementations must be thread-safe
// and never block.
#pragma once

#include "control/types.hpp"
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
  // The request of a control instant of a session whose controller is on the bus
  // (controller.external.transport = "dds"). Called by a simulation worker with the
  // session's lock held, so it must return at once; false when it could not be written
  // (the session then waits for its timeout, as for an absent controller).
  virtual bool publishControlRequest(const std::string& session_id, std::uint64_t seq, double t,
                                     double Ts, const control::ControlInput& request) {
    (void)session_id, (void)seq, (void)t, (void)Ts, (void)request;
    return false;
  }
  // Whether a controller is on the bus now (a reader of the control requests is matched).
  virtual bool controllerMatched() const { return false; }
  // What was published for a session, as JSON for GET /api/sessions/{id} ("dds").
  virtual nlohmann::json counters(const std::string& session_id) const = 0;
  // The session was deleted: drop what is kept for it.
  virtual void forgetSession(const std::string& session_id) = 0;
};

}  // namespace amsim::engine
