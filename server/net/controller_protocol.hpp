// The controller socket GET /api/sessions/{id}/control: one external controller per
// session. The session pushes {"type": "control_request", ...} frames and its state events
// into the socket's channel; the client answers {"op": "control", "seq": k, "u": [8]}.
// An accepted command gets no reply (the next request is the acknowledgement); an ignored
// one gets {"type": "control_ignored", "seq", "awaited", "reason"}, a bad one
// {"type": "error", "status", "error": {"code", "message", "path"}}.
#pragma once

#include "server/engine/client_channel.hpp"
#include "server/engine/session.hpp"

#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace amsim::net {

class ControllerProtocol {
 public:
  ControllerProtocol(std::shared_ptr<engine::Session> session, std::shared_ptr<engine::ClientChannel> channel);
  ~ControllerProtocol();  // detaches

  // Attaches the controller; on refusal (another controller, a built-in law, an ended
  // session) returns the error message to send before closing the socket.
  std::optional<std::string> attach();
  // One message in; the reply, if any (never throws).
  std::optional<std::string> handle(std::string_view text);

 private:
  std::shared_ptr<engine::Session> session_;
  std::shared_ptr<engine::ClientChannel> channel_;
  bool attached_ = false;
};

}  // namespace amsim::net
