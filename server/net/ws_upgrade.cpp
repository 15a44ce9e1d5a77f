// Router::resolveUpgrade: which WebSocket a request asks for (the stream, /api/ws, the
// controller socket or Foxglove), after the same access check as the API.
#include "server/net/router.hpp"

#include "server/engine/stream_rate.hpp"

#include <algorithm>

namespace amsim::net {

namespace {
// foxglove.websocket.v1 when the client offers it, else foxglove.sdk.v1 (which newer
// clients offer first); a client that offers neither does not speak the protocol.
std::string foxgloveSubprotocol(const HttpRequest& request) {
  const std::string* offered = request.header("sec-websocket-protocol");
  std::vector<std::string> names;
  if (offered) {
    std::string name;
    for (char c : *offered + ",") {
      if (c == ',') {
        if (!name.empty()) names.push_back(name);
        name.clear();
      } else if (c != ' ' && c != '\t') {
        name += c;
      }
    }
  }
  for (const char* wanted : {"foxglove.websocket.v1", "foxglove.sdk.v1"})
    if (std::find(names.begin(), names.end(), wanted) != names.end()) return wanted;
  throw HttpError(400, "unsupported_subprotocol",
                  "the Foxglove endpoint needs Sec-WebSocket-Protocol foxglove.websocket.v1 or foxglove.sdk.v1",
                  "sec-websocket-protocol");
}
}  // namespace

std::variant<WsTarget, HttpResponse> Router::resolveUpgrade(const HttpRequest& request) {
  try {
    const Target target = parseTarget(request.target);
    checkAccess(access_, request, target);
    if (target.path == "/api/ws") {
      rejectUnknownQuery(target, {});
      return WsTarget{WsTarget::Kind::kControl, "", 0.0, ""};
    }
    if (target.path == "/foxglove") {
      rejectUnknownQuery(target, {"session", "hz"});
      WsTarget fox{WsTarget::Kind::kFoxglove, "", 0.0, foxgloveSubprotocol(request)};
      // Any run, live or archived (an ended one is replayed: FoxgloveProtocol); unknown: 404.
      if (target.query.count("session")) fox.session = sessions_.describe(target.query.at("session")).at("id").get<std::string>();
      if (target.query.count("hz")) fox.hz = engine::requireStreamHz(queryNumber(target, "hz", 0.0), "hz");
      return fox;
    }
    const auto parts = splitPath(target.path);
    if (parts.size() == 4 && parts[0] == "api" && parts[1] == "sessions" && parts[3] == "stream") {
      rejectUnknownQuery(target, {"hz"});
      auto session = sessions_.get(parts[2]);
      double hz = 0.0;  // the session's stream_hz
      if (target.query.count("hz")) hz = engine::requireStreamHz(queryNumber(target, "hz", 0.0), "hz");
      return WsTarget{WsTarget::Kind::kStream, session->id(), hz, ""};
    }
    if (parts.size() == 4 && parts[0] == "api" && parts[1] == "sessions" && parts[3] == "control") {
      rejectUnknownQuery(target, {"encoding", "fields"});
      // The request format is the controller's to choose; a bad one is refused before the
      // upgrade, naming the parameter and the value.
      engine::ControlRequestFormat format;
      if (auto it = target.query.find("encoding"); it != target.query.end())
        format.encoding = engine::controlEncodingFromName(it->second, "encoding");
      if (auto it = target.query.find("fields"); it != target.query.end())
        format.fields = engine::requestFieldMaskFromList(it->second, "fields");
      auto session = sessions_.get(parts[2]);
      return WsTarget{WsTarget::Kind::kController, session->id(), 0.0, "", format};
    }
    return errorResponse(404, "not_found", "no WebSocket endpoint at " + target.path, "");
  } catch (...) {
    return errorResponseForCurrentException();
  }
}

}  // namespace amsim::net
