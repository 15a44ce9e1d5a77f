// Where sessions hand samples, lifecycle events and (external control over DDS) control
// requests to an external bus, without the engine depending on it. serve_command adapts
// dds::DdsBridge to this; with --no-dds there is none. Implementations must be thread-safe
// and never block.
#pragma once

#include "control/types.hpp"
#include "sim/sample.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace amsim::engine {

struct SessionEventInfo {
  std::string session_id;
  std::uint64_t seq = 0;
  double t = 0.0;
  std::string state, controller, message;
  std::string metrics_json;  // "" unless the run ended
};

// One session on the bus, opened with the session and owned by it. Its counts live here
// (atomics), so publishing looks nothing up and the bus keeps nothing per session.
class BusSession {
 public:
  // A session dropped before it ended is ended here.
  virtual ~BusSession() = default;
  // seq is the sample's step number (unique and increasing within a session).
  virtual bool publishSample(std::uint64_t seq, const sim::Sample& sample) = 0;
  virtual bool publishEvent(const SessionEventInfo& event) = 0;
  // The session has ended (after its last event): once everything it published is written,
  // its instances are disposed on the bus. Once only.
  virtual void end() = 0;
  // {"state", "torque", "events", "dropped", "unmatched", "pending"} for the "dds" field of
  // a description; `pending` counts what is queued and not yet written.
  virtual nlohmann::json counters() const = 0;
  // Nothing queued is left: the counts are final unless more is published.
  virtual bool drained() const = 0;
};

class ExternalPublisher {
 public:
  virtual ~ExternalPublisher() = default;
  // `names` and `units` ("m" or "rad") of the session's coordinates, for the readers of
  // the n-sized topics.
  virtual std::unique_ptr<BusSession> openSession(const std::string& session_id, const std::vector<std::string>& names,
                                                  const std::vector<std::string>& units) = 0;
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
  // Every session's counts summed, ended ones included, for /api/stats ("dds").
  virtual nlohmann::json totals() const = 0;
};

}  // namespace amsim::engine
