// Publishes simulation sessions on DDS (topics amsim/state, amsim/torque, amsim/session of
// idl/amsim.idl; with ros2_mirror also the ROS 2 types on rt/amsim/...). One participant;
// the DataWriters are driven by the bridge's own thread, fed through a bounded queue, so a
// simulation worker calling publishSample never waits on the network.
#pragma once

#include "sim/sample.hpp"

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace amsim::dds {

struct DdsOptions {
  int domain = 0;
  std::string profile_file;  // Fast DDS XML; "" = FASTRTPS_DEFAULT_PROFILES_FILE or defaults
  bool ros2_mirror = false;  // also publish the unkeyed ROS 2 mirror types on rt/amsim/...
  std::size_t queue_capacity = 16384;  // queued samples + events before drops start
};

struct SessionEventInfo {
  std::string session_id;
  std::uint64_t seq = 0;
  double t = 0;
  std::string state, controller, message;
  std::string metrics_json;  // "" when not final
};

class DdsBridge {
 public:
  // Creates the participant, topics and writers. Throws std::runtime_error naming the step
  // that failed (bad profile file, domain id out of range, ...).
  static std::unique_ptr<DdsBridge> create(const DdsOptions&);
  // Writes what is queued and waits for reliable readers to acknowledge, within one bounded
  // budget (1 s; what is still queued after it is dropped), then unmatches the readers and
  // deletes every DDS entity, so no shared-memory segments are left behind. Bounded even
  // with a stalled or badly lagging reader.
  virtual ~DdsBridge();
  DdsBridge(const DdsBridge&) = delete;
  DdsBridge& operator=(const DdsBridge&) = delete;

  // Thread-safe and never blocks the caller (bounded queue; returns false and counts a drop
  // when full). `seq` is the sample's index within its session.
  bool publishSample(const std::string& session_id, std::uint64_t seq, const sim::Sample& s);
  bool publishEvent(const SessionEventInfo& event);

  // Samples (and events) written per topic for one session; `dropped` counts queue
  // overflows and failed writes. Zeros for an unknown session.
  struct Counters {
    std::uint64_t state = 0, torque = 0, events = 0, dropped = 0;
  };
  Counters counters(const std::string& session_id) const;
  // Forgets a deleted session: its counters and its DDS instances (history memory). Never
  // blocks: the writer thread unregisters the instances after the session's queued items
  // (unregistering takes the writers' locks, which a stalled reliable reader can hold).
  void forgetSession(const std::string& session_id);

  // Readers currently matched on one of the bridge's topics (topics.hpp), e.g. for tools
  // that wait for their subscribers; 0 for a topic the bridge does not write.
  int matchedReaders(const std::string& topic) const;
  // Waits until everything queued so far is written and acknowledged by reliable readers.
  bool flush(std::chrono::milliseconds timeout);
  // A one-line note when a fallback was taken at creation (e.g. no shared memory), else "".
  const std::string& note() const;

 private:
  struct Impl;
  explicit DdsBridge(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace amsim::dds
