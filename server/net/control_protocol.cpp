#include "server/net/control_protocol.hpp"

#include "server/engine/binary_control_frame.hpp"
#include "server/engine/control_request_format.hpp"
#include "server/engine/stream_rate.hpp"
#include "server/io/json_text.hpp"
#include "server/net/api_error.hpp"
#include "server/net/json_body.hpp"

#include <cmath>

namespace amsim::net {

using nlohmann::json;

namespace {
const char* kOps =
    "start, get, list, stats, set_gains, set_disturbance, pause, resume, stop, delete, "
    "commands, subscribe, unsubscribe, control_attach, control, control_detach, study_start, study_get, "
    "study_list, study_cancel, study_subscribe, study_unsubscribe";

// The "study" field of a study op: an id (or "*" where `star` allows it).
std::string studyIdOf(const json& request, bool star = false) {
  if (!request.contains("study"))
    throw Error(ErrorKind::kInvalidInput, "missing_field",
                std::string("this op needs \"study\": the study id") + (star ? " or \"*\"" : ""), "study");
  if (!request["study"].is_string())
    throw Error(ErrorKind::kInvalidInput, "invalid_type", "study must be a string id", "study");
  std::string id = request["study"].get<std::string>();
  if (id == "*" && !star) throw Error(ErrorKind::kInvalidInput, "invalid_value", "this op needs one study id, not \"*\"", "study");
  return id;
}

// A subscription's rate: 0 (the session's stream_hz) unless "hz" is given.
double hzOf(const json& request) {
  if (!request.contains("hz")) return 0.0;
  const json& v = request["hz"];
  if (!v.is_number()) throw fieldError("hz", "hz must be a number in (0, 100000]", "invalid_type");
  return engine::requireStreamHz(v.get<double>(), "hz");
}

// The request format a control_attach asks for: "encoding" ("json", the default, or
// "binary") and "fields" (an array of request field names; all by default).
engine::ControlRequestFormat requestFormatOf(const json& request) {
  engine::ControlRequestFormat format;
  if (request.contains("encoding")) {
    if (!request["encoding"].is_string())
      throw fieldError("encoding", "encoding must be \"json\" or \"binary\"", "invalid_type");
    format.encoding = engine::controlEncodingFromName(request["encoding"].get<std::string>(), "encoding");
  }
  if (request.contains("fields")) {
    const json& fields = request["fields"];
    if (!fields.is_array())
      throw fieldError("fields", "fields must be an array of request field names, e.g. [\"xi\", \"e\", \"M0\"]",
                       "invalid_type");
    std::vector<std::string> names;
    for (std::size_t i = 0; i < fields.size(); ++i) {
      if (!fields[i].is_string())
        throw fieldError("fields." + std::to_string(i), "a field name is a string", "invalid_type");
      names.push_back(fields[i].get<std::string>());
    }
    format.fields = engine::requestFieldMask(names, "fields", true);
  }
  return format;
}

// {"type": "error", "id", "status", "error": {...}}: the reply to a request that failed
// (for the exception being handled), `extra` its other fields.
std::string errorReply(const json& id, json extra = json::object()) {
  json frame = errorFrameForCurrentException();
  frame["id"] = id;
  frame.update(extra);
  return io::toText(frame);
}
}  // namespace

ControlProtocol::ControlProtocol(engine::SessionManager& sessions,
                                 std::shared_ptr<engine::ClientChannel> channel)
    : sessions_(sessions), channel_(std::move(channel)) {}

ControlProtocol::~ControlProtocol() {
  sessions_.studies().unsubscribeAll(channel_->id());
  for (const auto& id : controlling_) {
    try {
      sessions_.get(id)->detachController(channel_->id());
    } catch (const Error&) {
      // deleted meanwhile
    }
  }
  for (const auto& id : subscribed_) {
    try {
      sessions_.get(id)->unsubscribe(channel_->id());
    } catch (const Error&) {
      // deleted meanwhile
    }
  }
}

std::string ControlProtocol::sessionIdOf(const json& request) {
  if (!request.contains("session"))
    throw Error(ErrorKind::kInvalidInput, "missing_field", "this op needs \"session\": the session id", "session");
  if (!request["session"].is_string())
    throw Error(ErrorKind::kInvalidInput, "invalid_type", "session must be a string id", "session");
  return request["session"].get<std::string>();
}

std::shared_ptr<engine::Session> ControlProtocol::sessionOf(const json& request) {
  return sessions_.get(sessionIdOf(request));
}

std::string ControlProtocol::handle(std::string_view text) {
  json id = nullptr;
  try {
    const json request = parseJsonBody(text);
    if (!request.is_object()) throw Error(ErrorKind::kInvalidInput, "invalid_type", "a request must be a JSON object", "");
    if (!request.contains("id"))
      throw Error(ErrorKind::kInvalidInput, "missing_field", "every request needs an \"id\" (echoed in the reply)", "id");
    id = request["id"];
    if (!id.is_number() && !id.is_string())
      throw Error(ErrorKind::kInvalidInput, "invalid_type", "id must be a number or a string", "id");
    if (!request.contains("op") || !request["op"].is_string())
      throw Error(ErrorKind::kInvalidInput, "missing_field", std::string("every request needs an \"op\": one of ") + kOps, "op");
    const std::string op = request["op"].get<std::string>();
    json result = dispatch(op, request);
    return io::toText(json{{"type", "reply"}, {"id", id}, {"op", op}, {"result", std::move(result)}});
  } catch (...) {
    return errorReply(id);
  }
}

json ControlProtocol::dispatch(const std::string& op, const json& request) {
  if (op == "start") {
    json body = request;
    body.erase("op");
    body.erase("id");
    bool subscribe = false;
    double hz = 0.0;
    if (body.contains("subscribe")) {
      const json s = body["subscribe"];
      body.erase("subscribe");
      if (s.is_boolean()) {
        subscribe = s.get<bool>();
      } else if (s.is_number()) {
        subscribe = true;
        hz = engine::requireStreamHz(s.get<double>(), "subscribe");
      } else {
        throw Error(ErrorKind::kInvalidInput, "invalid_type", "subscribe must be a boolean or a rate in Hz", "subscribe");
      }
    }
    auto session = sessions_.create(body);
    if (subscribe) {
      session->subscribe(channel_, hz);
      subscribed_.insert(session->id());
    }
    return session->describe();
  }
  if (op == "list") return sessions_.list();
  if (op == "stats") return sessions_.stats();
  if (op == "get") return sessions_.describe(sessionIdOf(request));
  if (op == "commands") return sessions_.commandLog(sessionIdOf(request));
  if (op == "set_gains") {
    auto session = sessionOf(request);
    if (!request.contains("gains")) throw Error(ErrorKind::kInvalidInput, "missing_field", "set_gains needs \"gains\"", "gains");
    return {{"id", session->id()}, {"command", session->patchGains(request["gains"])}};
  }
  if (op == "set_disturbance") {
    auto session = sessionOf(request);
    if (!request.contains("disturbance"))
      throw Error(ErrorKind::kInvalidInput, "missing_field", "set_disturbance needs \"disturbance\" (an array of terms)", "disturbance");
    return {{"id", session->id()}, {"command", session->patchDisturbance(request["disturbance"])}};
  }
  if (op == "pause" || op == "resume" || op == "stop") {
    auto session = sessionOf(request);
    json command = op == "pause" ? session->pause() : op == "stop" ? session->stop() : session->resume();
    return {{"id", session->id()}, {"state", engine::stateName(session->state())}, {"command", command}};
  }
  if (op == "delete") {
    const std::string id = sessionIdOf(request);
    if (subscribed_.count(id)) {
      try {
        sessions_.get(id)->unsubscribe(channel_->id());
      } catch (const Error&) {
        // already gone from memory
      }
      subscribed_.erase(id);
    }
    sessions_.remove(id);
    return {{"id", id}, {"deleted", true}};
  }
  if (op == "subscribe") {
    auto session = sessionOf(request);
    const double hz = hzOf(request);
    session->subscribe(channel_, hz);
    subscribed_.insert(session->id());
    return {{"session", session->id()}, {"subscribed", true}, {"hz", hz > 0.0 ? json(hz) : json(nullptr)}};
  }
  if (op == "unsubscribe") {
    auto session = sessionOf(request);
    session->unsubscribe(channel_->id());
    subscribed_.erase(session->id());
    return {{"session", session->id()}, {"subscribed", false}};
  }
  // The controller socket's operation on this socket: requests arrive here as
  // {"type": "control_request", ...} frames once attached.
  if (op == "control_attach") {
    auto session = sessionOf(request);
    engine::ControlRequestFormat format = requestFormatOf(request);
    format.link = last_link_ + 1;
    session->attachController(channel_, format);
    last_link_ = format.link;
    controlling_.insert(session->id());
    std::erase_if(links_, [&](const auto& entry) { return entry.second == session->id(); });
    links_[format.link] = session->id();
    return {{"session", session->id()},
            {"attached", true},
            {"encoding", engine::controlEncodingName(format.encoding)},
            {"fields", engine::requestFieldNames(format.fields)},
            {"link", format.link}};
  }
  if (op == "control") {
    auto session = sessionOf(request);
    if (!controlling_.count(session->id()))
      throw Error(ErrorKind::kConflict, "not_attached",
                  "this socket is not the controller of session " + session->id() + " (send control_attach first)", "session");
    return session->submitControl(request);
  }
  if (op == "control_detach") {
    auto session = sessionOf(request);
    session->detachController(channel_->id());
    controlling_.erase(session->id());
    std::erase_if(links_, [&](const auto& entry) { return entry.second == session->id(); });
    return {{"session", session->id()}, {"attached", false}};
  }
  if (op.rfind("study_", 0) == 0) return dispatchStudy(op, request);
  throw Error(ErrorKind::kInvalidInput, "unknown_op", "unknown op '" + op + "' (expected one of " + kOps + ")", "op");
}

std::optional<std::string> ControlProtocol::handleBinary(std::string_view frame) {
  if (engine::holdsJsonText(frame)) return handle(frame);
  const std::string* session_id = nullptr;
  try {
    const engine::BinaryCommand command = engine::readBinaryCommand(frame);
    const auto link = links_.find(command.link);
    if (link == links_.end())
      throw Error(ErrorKind::kConflict, "not_attached",
                  "link " + std::to_string(command.link) +
                      " names no control attachment of this socket: copy the link of the request answered "
                      "(control_attach's reply gives it)",
                  "link");
    session_id = &link->second;
    const auto answer = sessions_.get(*session_id)->acceptControl(command.seq, command.u, command.count);
    if (answer.accepted) return std::nullopt;
    json ignored = engine::Session::controlAnswerJson(answer, command.seq);
    ignored.erase("accepted");
    ignored["type"] = "control_ignored";
    ignored["session"] = *session_id;
    ignored["seq"] = command.seq;
    return io::toText(ignored);
  } catch (...) {
    return errorReply(nullptr, session_id ? json{{"session", *session_id}} : json::object());
  }
}

void ControlProtocol::onText(std::string_view message) {
  channel_->pushEvent(std::make_shared<const std::string>(handle(message)));
}

void ControlProtocol::onBinary(std::string_view message) {
  if (auto reply = handleBinary(message)) channel_->pushEvent(std::make_shared<const std::string>(std::move(*reply)));
}

json ControlProtocol::dispatchStudy(const std::string& op, const json& request) {
  engine::StudyService& studies = sessions_.studies();
  if (op == "study_start") {
    if (!request.contains("spec"))
      throw Error(ErrorKind::kInvalidInput, "missing_field", "study_start needs \"spec\": the study spec", "spec");
    return studies.create(request["spec"]);
  }
  if (op == "study_list") return studies.list();
  if (op == "study_get") return studies.describe(studyIdOf(request));
  if (op == "study_cancel") return studies.cancel(studyIdOf(request));
  if (op == "study_subscribe") {
    const std::string id = studyIdOf(request, true);
    studies.subscribe(channel_, id);
    return {{"study", id}, {"subscribed", true}};
  }
  if (op == "study_unsubscribe") {
    const std::string id = studyIdOf(request, true);
    studies.unsubscribe(channel_->id(), id);
    return {{"study", id}, {"subscribed", false}};
  }
  throw Error(ErrorKind::kInvalidInput, "unknown_op", "unknown op '" + op + "' (expected one of " + kOps + ")", "op");
}

}  // namespace amsim::net
