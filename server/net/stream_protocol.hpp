// The telemetry stream GET /api/sessions/{id}/stream: on open the connection subscribes to
// the session at `hz` (0 = its stream_hz) and gets its sample frames and events; an unknown
// or archived session gets one error frame {"type": "error", "status", "error": {...}}.
// What the client sends is ignored.
#pragma once

#include "server/engine/client_channel.hpp"
#include "server/engine/session_manager.hpp"
#include "server/net/ws_protocol.hpp"

#include <memory>
#include <string>
#include <string_view>

namespace amsim::net {

class StreamProtocol final : public WsProtocol {
 public:
  StreamProtocol(engine::SessionManager& sessions, std::shared_ptr<engine::ClientChannel> channel, std::string session,
                 double hz);

  void onOpen() override;
  void onText(std::string_view) override {}
  void onBinary(std::string_view) override {}
  void onClose() override;  // unsubscribes

 private:
  engine::SessionManager& sessions_;
  std::shared_ptr<engine::ClientChannel> channel_;
  const std::string session_id_;
  const double hz_;
  std::shared_ptr<engine::Session> session_;  // once subscribed
};

}  // namespace amsim::net
