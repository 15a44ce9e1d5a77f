// The controller socket GET /api/sessions/{id}/control: one external controller per
// session. The session pushes control requests (JSON text frames {"type": "control_request",
// ...}, or binary frames when the controller connected with ?encoding=binary; with the
// fields it asked for) and its state events (JSON) into the socket's channel; the client
// answers {"op": "control", "seq": k, "u": [8]} as text, or the binary command
// (engine/binary_control_frame.hpp) as a binary frame, whatever its requests' encoding.
// An accepted command gets no reply (the next request is the acknowledgement); an ignored
// one gets {"type": "control_ignored", "seq", "awaited", "reason"}, a bad one
// {"type": "error", "status", "error": {"code", "message", "path"}}.
#pragma once

#include "server/engine/client_channel.hpp"
#include "server/engine/control_request_format.hpp"
#include "server/engine/session.hpp"
#include "server/net/ws_protocol.hpp"

#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace amsim::net {

class ControllerProtocol final : public WsProtocol {
 public:
  ControllerProtocol(std::shared_ptr<engine::Session> session, std::shared_ptr<engine::ClientChannel> channel,
                     engine::ControlRequestFormat format = {});
  ~ControllerProtocol() override;  // detaches

  // WsProtocol: attaches on open; a refused controller gets the error frame, its messages
  // are not read and the socket closes once the error is written.
  void onOpen() override;
  void onText(std::string_view message) override;
  void onBinary(std::string_view message) override;
  bool closeWhenFlushed() const override { return refused_; }

  // Attaches the controller; on refusal (another controller, a built-in law, an ended
  // session) returns the error message to send before closing the socket.
  std::optional<std::string> attach();
  // One text message in; the reply, if any (never throws). A well-formed command is read
  // without a JSON tree (scanControlCommand); anything else by the full parse.
  std::optional<std::string> handle(std::string_view text);
  // One binary message in (a binary command, or JSON text sent as a binary frame); the
  // reply, if any (never throws). An accepted binary command allocates nothing.
  std::optional<std::string> handleBinary(std::string_view frame);

 private:
  std::optional<std::string> handleParsed(std::string_view text);
  std::optional<std::string> submit(std::uint64_t seq, const double* u, std::size_t n);

  std::shared_ptr<engine::Session> session_;
  std::shared_ptr<engine::ClientChannel> channel_;
  const engine::ControlRequestFormat format_;
  bool attached_ = false;
  bool refused_ = false;
};

}  // namespace amsim::net
