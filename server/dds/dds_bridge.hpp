// Publishes simulation sessions on DDS (topics amsim/state, amsim/torque, amsim/session of
// idl/amsim.idl, and the n-coordinate amsim/v2/state, amsim/v2/torque, amsim/v2/vehicle of
// idl/amsim_v2.idl; with ros2_mirror also the ROS 2 types on rt/amsim/...). One participant;
// the sample and event writers are driven by the bridge's own thread, fed through a bounded
// queue, so a simulation worker calling publishSample never waits on the network.
// External control: the bridge writes amsim/control_request (straight from the caller,
// since lockstep latency matters and a keep-last write does not wait for readers) and
// reads amsim/control_command, handing each command to a ControlHandler (v2: the same on
// amsim/v2/control_request and amsim/v2/control_command).
// Version rule: the v1 topics carry sessions of exactly 8 coordinates, as they always did;
// the v2 topics carry every session.
#pragma once

#include "control/types.hpp"
#include "server/dds/vehicle.hpp"
#include "sim/sample.hpp"

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace amsim::dds {

// Which versions of the sample and control topics the bridge creates (amsim/session, which
// has no coordinates, is always there): `serve --dds-topics v1|v2|both`.
enum class TopicVersions { kV1, kV2, kBoth };
// "v1", "v2" or "both"; nullopt for anything else.
std::optional<TopicVersions> parseTopicVersions(std::string_view text);
const char* topicVersionsName(TopicVersions versions);

struct DdsOptions {
  int domain = 0;
  std::string profile_file;  // Fast DDS XML; "" = FASTRTPS_DEFAULT_PROFILES_FILE or defaults
  bool ros2_mirror = false;  // also publish the unkeyed ROS 2 mirror types on rt/amsim/...
  std::size_t queue_capacity = 16384;  // queued samples + events before drops start
  TopicVersions topics = TopicVersions::kBoth;
};

struct SessionEventInfo {
  std::string session_id;
  std::uint64_t seq = 0;
  double t = 0;
  std::string state, controller, message;
  std::string metrics_json;  // "" when not final
};

// Where the bridge delivers what external controllers send. Both are called from Fast DDS
// threads and must not block for long.
struct ControlHandler {
  // A ControlCommand arrived (amsim/control_command or its ROS 2 mirror): u has n elements.
  std::function<void(const std::string& session_id, std::uint64_t seq, const double* u, std::size_t n)> command;
  // The readers of amsim/control_request changed: `matched` is whether any is matched now,
  // `joined` whether a new one came (pending requests should be written again for it).
  // Called from the bridge's own notifier thread, never from inside Fast DDS.
  std::function<void(bool matched, bool joined)> readers_changed;
};

class DdsBridge {
 public:
  // Creates the participant, topics and writers. Throws amsim::Error (out_of_range, path
  // "domain" or "queue_capacity"; invalid_dds_profile) for a bad option, and of kind
  // kUnavailable (dds_unavailable) naming the entity Fast DDS refused.
  static std::unique_ptr<DdsBridge> create(const DdsOptions&);
  // Writes what is queued and waits for reliable readers to acknowledge, within one bounded
  // budget (1 s; what is still queued after it is dropped), then unmatches the readers and
  // deletes every DDS entity, so no shared-memory segments are left behind. Bounded even
  // with a stalled or badly lagging reader.
  virtual ~DdsBridge();
  DdsBridge(const DdsBridge&) = delete;
  DdsBridge& operator=(const DdsBridge&) = delete;

  // One session's traffic: its counts, kept as atomics that the caller and the writer thread
  // update and anyone reads without a lock, so publishing for a session looks nothing up.
  // Owned by the session (and by its items still queued), never by the bridge: the bridge
  // keeps nothing per session, so its memory does not grow with the sessions it served.
  struct SessionTraffic {
    explicit SessionTraffic(std::string id, VehicleDescription v = {})
        : session_id(std::move(id)), vehicle(std::move(v)) {}
    const std::string session_id;
    // Its coordinates' names and units as given to openSession; empty: guessed from the
    // first sample's size (guessVehicleFromSampleSize).
    const VehicleDescription vehicle;
    // Set by the first publishSample, which queues the session's description (the vehicle
    // sample, the note that it goes to v2 only): once per session.
    std::atomic<bool> described{false};
    std::atomic<std::uint64_t> state{0}, torque{0}, events{0}, dropped{0}, unmatched{0};
    // Items handed to the writer thread, and those it has written, dropped or done.
    std::atomic<std::uint64_t> queued{0}, handled{0};
  };
  using SessionRef = std::shared_ptr<SessionTraffic>;
  // `vehicle`: the session's coordinate names and units for amsim/v2/vehicle, checked by
  // validateVehicle (throws amsim::Error naming the field); empty: guessed from the size of
  // the first sample. The vehicle sample is written when the first sample is published.
  SessionRef openSession(const std::string& session_id, VehicleDescription vehicle = {}) const;

  // Thread-safe and never blocks the caller (bounded queue; returns false and counts a drop
  // when full). `seq` is the sample's index within its session. A sample of 8 coordinates
  // goes to the v1 and v2 topics, any other only to v2 (logged once per session).
  bool publishSample(const SessionRef& session, std::uint64_t seq, const sim::Sample& s);
  bool publishEvent(const SessionRef& session, const SessionEventInfo& event);
  // The session has ended: once what it queued is written, its instances on every keyed
  // topic are disposed and unregistered (readers see NOT_ALIVE_DISPOSED; the writers free
  // the instances' history). Never blocks and is never dropped; what it queues counts in
  // `pending` until it is done.
  void endSession(const SessionRef& session);
  // The session is dropped from the server (deleted, evicted): after what it queued, its
  // amsim/session instance (the last events late joiners get) is unregistered. Never blocks.
  void forgetSession(const SessionRef& session);

  // Writes the request of a control instant on amsim/control_request (8 coordinates only)
  // and amsim/v2/control_request (and their ROS 2 mirrors) from the calling thread.
  // Thread-safe; does not wait for readers (keep-last 1 per session). False when a write
  // failed or no topic could carry it.
  bool publishControlRequest(const std::string& session_id, std::uint64_t seq, double t, double Ts,
                             const control::ControlInput& in);
  // True while a reader of amsim/control_request (or of its ROS 2 mirror) is matched.
  bool controllerMatched() const;
  // Installs the handler (an empty one detaches). When it returns, no call of the previous
  // handler is running or will start.
  void setControlHandler(ControlHandler handler);

  // Samples (and events) written per topic role: `state` counts a sample written on
  // amsim/state or amsim/v2/state (or both: once), `torque` likewise; `dropped` counts queue
  // overflows and failed writes; `unmatched` samples not written because no topic of their
  // role had a reader (volatile samples nobody could ever receive); `pending` the items
  // queued and not yet handled (0: the counts are final unless more is published).
  struct Counters {
    std::uint64_t state = 0, torque = 0, events = 0, dropped = 0, unmatched = 0, pending = 0;
  };
  static Counters counters(const SessionTraffic& session);
  // The same summed over every session the bridge has published for (pending: all queued).
  Counters totals() const;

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
