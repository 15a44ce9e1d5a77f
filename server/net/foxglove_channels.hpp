// What the Foxglove WebSocket connections of one server share: channel ids (the same
// topic has the same id on every connection; /tf is 1) and, per session, the messages of
// its latest sample serialized once for all Foxglove clients. FoxgloveEncoder is one
// client's view of one session (engine::FrameEncoder): it pushes the shared messages of
// the topics that client subscribed to, Time messages when the connection is bound to the
// session, and turns events into foxglove.Log messages and parameter updates.
//
// Queued frames are the Foxglove binary messages with the server's channel id in place
// of the subscription id ([0x01][u32 channel][u64 ns][payload], [0x02][u64 ns]); the
// connection's writer puts in its own subscription id. Text frames are protocol JSON.
#pragma once

#include "server/engine/client_channel.hpp"
#include "server/engine/frame_encoder.hpp"
#include "server/io/foxglove_messages.hpp"
#include "sim/model.hpp"
#include "sim/scenario.hpp"

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace amsim::net::foxglove {

using io::foxglove::Topic;
inline constexpr std::uint32_t kTransformsChannel = 1;
inline constexpr std::uint8_t kMessageData = 0x01;
inline constexpr std::uint8_t kTime = 0x02;
inline constexpr std::size_t kMessageHeader = 1 + 4 + 8;
// Telemetry messages a sample can bring one client: Time, state, control, tf.
inline constexpr std::size_t kMessagesPerSample = 4;

// [0x01][u32 channel][u64 ns][payload].
engine::Frame messageFrame(std::uint32_t channel, std::uint64_t ns, std::string_view payload);
engine::Frame timeFrame(std::uint64_t ns);

// One session's latest serialized sample, shared by its Foxglove encoders (guarded by the
// session's lock, under which every encoder call runs).
class SessionFrames {
 public:
  SessionFrames(std::string session_id, std::uint32_t first_channel, const sim::Scenario& scenario);
  const std::string& sessionId() const { return id_; }
  // Its names, frames and shapes (and the State and Control schemas they key).
  const io::foxglove::Vehicle& vehicle() const { return vehicle_; }
  std::uint32_t channelOf(Topic topic) const;
  // The frames of `sample` (serialized on first use for that step).
  const engine::Frame& state(const sim::Sample& sample);
  const engine::Frame& control(const sim::Sample& sample);
  const engine::Frame& transforms(const sim::Sample& sample);
  const engine::Frame& time(const sim::Sample& sample);

 private:
  void reset(const sim::Sample& sample);
  const std::string id_;
  const std::uint32_t first_channel_;
  const io::foxglove::Vehicle vehicle_;
  std::uint64_t step_ = ~0ull;
  engine::Frame state_, control_, transforms_, time_;
};

class ChannelRegistry {
 public:
  // The frames of a session, created on first use (with its block of channel ids).
  std::shared_ptr<SessionFrames> framesOf(const std::string& session_id, const sim::Scenario& scenario);
  void forget(const std::string& session_id);

 private:
  std::mutex mutex_;
  std::map<std::string, std::shared_ptr<SessionFrames>> sessions_;
  std::uint32_t next_channel_ = kTransformsChannel + 1;
};

class FoxgloveEncoder : public engine::FrameEncoder {
 public:
  FoxgloveEncoder(std::shared_ptr<SessionFrames> frames, bool send_time,
                  std::vector<io::foxglove::GainParameter> gain_shape);

  void sample(const sim::Sample& sample, engine::ClientChannel& channel) override;
  void event(const nlohmann::json& event, double t, engine::ClientChannel& channel) override;

  // Set by the connection (its strand); read by the session's worker.
  void setSubscribed(Topic topic, bool on);
  bool subscribed(Topic topic) const;
  // Parameter names (full "/amsim/<id>/gains/<name>") whose changes are pushed.
  void watchParameters(const std::vector<std::string>& names, bool on);

  const SessionFrames& frames() const { return *frames_; }

 private:
  const std::shared_ptr<SessionFrames> frames_;
  const bool send_time_;
  const std::vector<io::foxglove::GainParameter> gain_shape_;
  std::atomic<std::uint32_t> topics_{0};
  std::mutex watch_mutex_;
  std::set<std::string> watched_;
};

}  // namespace amsim::net::foxglove
