// The /api/ws control socket: JSON requests {"op", "id", ...} carrying the same operations
// as the HTTP API, each answered by {"type": "reply", "id", "op", "result"} or
// {"type": "error", "id", "status", "error": {"code", "message", "path"}}. Subscriptions deliver
// the sessions' telemetry and events on the same socket through its ClientChannel. A
// session this socket controls (control_attach) may take binary commands too: a binary
// frame names its attachment by the link the control_attach reply gave.
#pragma once

#include "server/engine/client_channel.hpp"
#include "server/engine/session_manager.hpp"
#include "server/net/ws_protocol.hpp"

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>

namespace amsim::net {

class ControlProtocol final : public WsProtocol {
 public:
  ControlProtocol(engine::SessionManager& sessions, std::shared_ptr<engine::ClientChannel> channel);
  ~ControlProtocol() override;  // unsubscribes everything

  // WsProtocol: each message's reply, if any, goes into the channel.
  void onOpen() override {}
  void onText(std::string_view message) override;
  void onBinary(std::string_view message) override;

  // One request in, one reply out (never throws).
  std::string handle(std::string_view text);
  // One binary message in (a binary control command); the reply, if any: none when
  // accepted, {"type": "control_ignored", "session", ...} or {"type": "error", ...}
  // (never throws). JSON text sent as a binary frame is a request as handle() reads it.
  std::optional<std::string> handleBinary(std::string_view frame);

 private:
  nlohmann::json dispatch(const std::string& op, const nlohmann::json& request);
  nlohmann::json dispatchStudy(const std::string& op, const nlohmann::json& request);
  static std::string sessionIdOf(const nlohmann::json& request);
  std::shared_ptr<engine::Session> sessionOf(const nlohmann::json& request);

  engine::SessionManager& sessions_;
  std::shared_ptr<engine::ClientChannel> channel_;
  std::set<std::string> subscribed_;
  std::set<std::string> controlling_;  // sessions this socket is the controller of
  // Their attachments by link (the number binary requests carry and commands copy): 1, 2, ...
  // in the order of control_attach, never reused on this socket.
  std::map<std::uint32_t, std::string> links_;
  std::uint32_t last_link_ = 0;
};

}  // namespace amsim::net
