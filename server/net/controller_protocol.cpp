#include "server/net/controller_protocol.hpp"

#include "server/io/json_text.hpp"
#include "server/net/api_error.hpp"
#include "server/net/json_body.hpp"

namespace amsim::net {

using nlohmann::json;

namespace {

std::string errorMessage(int status, json error) {
  error["type"] = "error";
  error["status"] = status;
  return io::toText(error);
}

}  // namespace

ControllerProtocol::ControllerProtocol(std::shared_ptr<engine::Session> session,
                                       std::shared_ptr<engine::ClientChannel> channel)
    : session_(std::move(session)), channel_(std::move(channel)) {}

ControllerProtocol::~ControllerProtocol() {
  if (attached_) session_->detachController(channel_->id());
}

std::optional<std::string> ControllerProtocol::attach() {
  try {
    session_->attachController(channel_);
    attached_ = true;
    return std::nullopt;
  } catch (const Error& e) {
    return errorMessage(httpStatus(e), errorJson(e));
  }
}

std::optional<std::string> ControllerProtocol::handle(std::string_view text) {
  try {
    const json message = parseJsonBody(text);
    if (!message.is_object() || !message.contains("op") || message["op"] != "control")
      throw fieldError("op", "the controller socket takes {\"op\": \"control\", \"seq\": k, \"u\": [8]}", "unknown_op");
    json result = session_->submitControl(message);
    if (result["accepted"].get<bool>()) return std::nullopt;
    result.erase("accepted");
    result["type"] = "control_ignored";
    result["seq"] = message["seq"];
    return io::toText(result);
  } catch (const Error& e) {
    return errorMessage(httpStatus(e), errorJson(e));
  } catch (const std::exception& e) {
    return errorMessage(500, errorJson("internal_error", e.what(), ""));
  }
}

}  // namespace amsim::net
