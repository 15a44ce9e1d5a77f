// The /api/ws control socket: JSON requests {"op", "id", ...} carrying the same operations
// as the HTTP API, each answered by {"type": "reply", "id", "op", "result"} or
// {"type": "error", "id", "error": {"code", "message", "path"}}. Subscriptions deliver
// the sessions' telemetry and events on the same socket through its ClientChannel.
#pragma once

#include "server/engine/client_channel.hpp"
#include "server/engine/session_manager.hpp"

#include <memory>
#include <set>
#include <string>
#include <string_view>

namespace amsim::net {

class ControlProtocol {
 public:
  ControlProtocol(engine::SessionManager& sessions, std::shared_ptr<engine::ClientChannel> channel);
  ~ControlProtocol();  // unsubscribes everything

  // One request in, one reply out (never throws).
  std::string handle(std::string_view text);

 private:
  nlohmann::json dispatch(const std::string& op, const nlohmann::json& request);
  nlohmann::json dispatchStudy(const std::string& op, const nlohmann::json& request);
  static std::string sessionIdOf(const nlohmann::json& request);
  std::shared_ptr<engine::Session> sessionOf(const nlohmann::json& request);

  engine::SessionManager& sessions_;
  std::shared_ptr<engine::ClientChannel> channel_;
  std::set<std::string> subscribed_;
  std::set<std::string> controlling_;  // sessions this socket is the controller of
};

}  // namespace amsim::net
