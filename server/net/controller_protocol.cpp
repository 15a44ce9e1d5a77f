#include "server/net/controller_protocol.hpp"

#include "server/engine/binary_control_frame.hpp"
#include "server/io/json_text.hpp"
#include "server/net/api_error.hpp"
#include "server/net/control_command_scan.hpp"
#include "server/net/json_body.hpp"

namespace amsim::net {

using nlohmann::json;

namespace {

// The error frame for the exception being handled.
std::string errorMessage() { return io::toText(errorFrameForCurrentException()); }

// The reply to a command that was not applied because its seq was not awaited.
std::string ignoredMessage(const engine::Session::ControlAnswer& answer, std::uint64_t seq) {
  json result = engine::Session::controlAnswerJson(answer, seq);
  result.erase("accepted");
  result["type"] = "control_ignored";
  result["seq"] = seq;
  return io::toText(result);
}

}  // namespace

ControllerProtocol::ControllerProtocol(std::shared_ptr<engine::Session> session,
                                       std::shared_ptr<engine::ClientChannel> channel,
                                       engine::ControlRequestFormat format)
    : session_(std::move(session)), channel_(std::move(channel)), format_(format) {}

ControllerProtocol::~ControllerProtocol() {
  if (attached_) session_->detachController(channel_->id());
}

std::optional<std::string> ControllerProtocol::attach() {
  try {
    session_->attachController(channel_, format_);
    attached_ = true;
    return std::nullopt;
  } catch (...) {
    return errorMessage();
  }
}

void ControllerProtocol::onOpen() {
  if (auto refused = attach()) {
    // Say why, then close once it is written.
    refused_ = true;
    channel_->pushEvent(std::make_shared<const std::string>(std::move(*refused)));
  }
}

void ControllerProtocol::onText(std::string_view message) {
  if (!attached_) return;  // refused: nothing it sends is read
  if (auto reply = handle(message)) channel_->pushEvent(std::make_shared<const std::string>(std::move(*reply)));
}

void ControllerProtocol::onBinary(std::string_view message) {
  if (!attached_) return;
  if (auto reply = handleBinary(message)) channel_->pushEvent(std::make_shared<const std::string>(std::move(*reply)));
}

std::optional<std::string> ControllerProtocol::submit(std::uint64_t seq, const double* u, std::size_t n) {
  const engine::Session::ControlAnswer answer = session_->acceptControl(seq, u, n);
  if (answer.accepted) return std::nullopt;
  return ignoredMessage(answer, seq);
}

std::optional<std::string> ControllerProtocol::handle(std::string_view text) {
  try {
    if (const auto command = scanControlCommand(text)) return submit(command->seq, command->u, static_cast<std::size_t>(command->count));
    return handleParsed(text);
  } catch (...) {
    return errorMessage();
  }
}

// Everything the scan did not take: the full parse, and its errors.
std::optional<std::string> ControllerProtocol::handleParsed(std::string_view text) {
  const json message = parseJsonBody(text);
  if (!message.is_object() || !message.contains("op") || message["op"] != "control")
    throw fieldError("op", "the controller socket takes {\"op\": \"control\", \"seq\": k, \"u\": [one number per coordinate]}", "unknown_op");
  json result = session_->submitControl(message);
  if (result["accepted"].get<bool>()) return std::nullopt;
  result.erase("accepted");
  result["type"] = "control_ignored";
  result["seq"] = message["seq"];
  return io::toText(result);
}

std::optional<std::string> ControllerProtocol::handleBinary(std::string_view frame) {
  if (engine::holdsJsonText(frame)) return handle(frame);
  try {
    const engine::BinaryCommand command = engine::readBinaryCommand(frame);
    if (command.link != format_.link)
      throw Error(ErrorKind::kConflict, "not_attached",
                  "link " + std::to_string(command.link) +
                      " is not this socket's control attachment: copy the request's link (0 on the controller socket)",
                  "link");
    return submit(command.seq, command.u, command.count);
  } catch (...) {
    return errorMessage();
  }
}

}  // namespace amsim::net
