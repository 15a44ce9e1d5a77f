// The Foxglove WebSocket protocol (foxglove.websocket.v1) of one connection, without
// sockets: serverInfo and advertise on start, subscribe/unsubscribe, parameters
// (getParameters, setParameters through the same validation and command log as
// PATCH /gains, subscribeParameterUpdates), and advertise/unadvertise as sessions come
// and go (refresh()). A connection bound to a run that has ended (in memory, or only in
// the archive) gets that run's recorded samples instead: thinned to at most
// kMaxReplaySamples, with Time on their sim times, the scene, reference path and events,
// replayed from its start whenever its subscriptions change (on the next refresh()), and a
// status that points to the run's MCAP export for every sample. Everything it sends goes
// through the connection's ClientChannel; all methods run on the connection's strand.
#pragma once

#include "server/engine/client_channel.hpp"
#include "server/engine/session_manager.hpp"
#include "server/net/foxglove_channels.hpp"
#include "server/net/ws_protocol.hpp"
#include "sim/model.hpp"
#include "sim/scenario.hpp"

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace amsim::net {

class FoxgloveProtocol final : public WsProtocol {
 public:
  // The most samples a replay of an ended run sends (every Nth of its history, and its last).
  static constexpr std::size_t kMaxReplaySamples = 2000;

  // `bound_session` empty: every live session is offered; otherwise only that one, and
  // the connection gets Time messages from its sim clock. `hz` 0 = each session's
  // stream_hz.
  FoxgloveProtocol(foxglove::ChannelRegistry& registry, engine::SessionManager& sessions,
                   std::shared_ptr<engine::ClientChannel> channel, std::string bound_session, double hz);
  ~FoxgloveProtocol() override;  // unsubscribes from every session

  // WsProtocol: start() on open, handle() for text, refresh() every tick; a binary message
  // gets a status (this server takes no clientPublish). Outgoing message data carries this
  // client's subscription id (a channel it does not subscribe is skipped), and the
  // channel's loss notice becomes a status message.
  void onOpen() override { start(); }
  void onText(std::string_view message) override { handle(message); }
  void onBinary(std::string_view message) override;
  void onTick() override { refresh(); }
  bool outgoing(engine::OutgoingFrame&& frame, WsWrite& write) override;

  // serverInfo, then the advertise of every channel.
  void start();
  // Advertises sessions that appeared and unadvertises those deleted since the last call.
  void refresh();
  // One client text message (never throws; problems go back as status messages).
  void handle(std::string_view text);
  // The client's subscription id for a server channel; nullopt when not subscribed.
  std::optional<std::uint32_t> subscriptionOf(std::uint32_t channel_id) const;

  static std::string statusMessage(int level, const std::string& message, const std::string& id = "");

 private:
  struct Offered {
    std::shared_ptr<engine::Session> session;
    std::shared_ptr<foxglove::FoxgloveEncoder> encoder;
  };
  struct ChannelRef {
    std::string session;  // empty for /tf
    foxglove::Topic topic;
  };

  // An ended run, replayed to a bound connection.
  struct Recorded {
    explicit Recorded(sim::Scenario s) : scenario(std::move(s)) {}
    sim::Scenario scenario;
    std::shared_ptr<foxglove::SessionFrames> frames;  // its channel ids and vehicle
    std::vector<sim::Sample> samples;
    std::vector<std::pair<double, nlohmann::json>> events;
    std::uint32_t topics = 0;  // subscribed, one bit per Topic
    bool pending = false;      // subscriptions changed since the last replay
  };

  void send(const nlohmann::json& message);
  void offerRecorded(nlohmann::json& channels);
  void replayRecorded();
  void offer(const std::shared_ptr<engine::Session>& session, nlohmann::json& channels);
  void withdraw(const std::string& session_id, nlohmann::json& channel_ids);
  void subscribe(const nlohmann::json& request);
  void unsubscribe(const nlohmann::json& request);
  void subscribeTopic(std::uint32_t channel_id, bool on);
  void getParameters(const nlohmann::json& request);
  void setParameters(const nlohmann::json& request);
  void watchParameters(const nlohmann::json& request, bool on);
  nlohmann::json parameterValues(const std::vector<std::string>& names) const;
  // The session a parameter name belongs to and the gain's name; nullopt when it is no
  // gain of an offered session.
  std::optional<std::pair<const Offered*, std::string>> parameterOf(const std::string& name) const;

  foxglove::ChannelRegistry& registry_;
  engine::SessionManager& sessions_;
  std::shared_ptr<engine::ClientChannel> channel_;
  const std::string bound_;
  const double hz_;
  std::map<std::string, Offered> offered_;
  std::map<std::uint32_t, ChannelRef> channels_;           // advertised, by server channel id
  std::map<std::uint32_t, std::uint32_t> subscriptions_;   // client subscription id -> channel id
  std::map<std::uint32_t, std::uint32_t> by_channel_;      // channel id -> client subscription id
  // Parameter names the client asked updates of, kept for sessions offered later too
  // (an unbound connection may name a session's gains before that session is advertised).
  std::set<std::string> watched_parameters_;
  std::unique_ptr<Recorded> recorded_;  // set when bound to an ended run
  std::array<char, foxglove::kMessageHeader> header_{};  // the message being written's, with our subscription id
};

}  // namespace amsim::net
