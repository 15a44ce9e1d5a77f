// The HTTP API as a pure function from request to response: the route table and its
// handlers here and in router.cpp, resolveUpgrade in ws_upgrade.cpp; target parsing
// (request_target.hpp) and the access check (access_control.hpp) are shared with the
// WebSocket upgrades. Never throws: client errors become 4xx
// {"error": {"code", "message", "path"}} bodies, anything unexpected a 500.
#pragma once

#include "server/engine/control_request_format.hpp"
#include "server/engine/session_manager.hpp"
#include "server/net/access_control.hpp"
#include "server/net/api_error.hpp"
#include "server/net/http_types.hpp"
#include "server/net/request_target.hpp"
#include "server/net/static_files.hpp"

#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace amsim::net {

HttpResponse errorResponse(int status, const std::string& code, const std::string& message,
                           const std::string& path = "");
// The one conversion of an amsim::Error into a response (status from its kind, or an
// HttpError's own status).
HttpResponse errorResponse(const Error& e);
// Inside a catch block: the response for the exception being handled (an Error, a JSON type
// error, anything else as a 500).
HttpResponse errorResponseForCurrentException();
HttpResponse jsonResponse(int status, const nlohmann::json& body);

// What a WebSocket upgrade asks for.
struct WsTarget {
  enum class Kind { kStream, kControl, kFoxglove, kController } kind;
  std::string session;  // for kStream and kController; for kFoxglove the bound session (empty: all)
  double hz = 0.0;      // for kStream and kFoxglove; 0 = the session's stream_hz
  std::string subprotocol;  // the Sec-WebSocket-Protocol chosen (kFoxglove)
  engine::ControlRequestFormat controller_format{};  // kController: ?encoding= and ?fields=
};

class Router {
 public:
  Router(engine::SessionManager& sessions, AccessConfig access, StaticFiles files);

  HttpResponse handle(const HttpRequest& request);
  // Checks token and Origin and resolves the target; an HttpResponse means refuse.
  std::variant<WsTarget, HttpResponse> resolveUpgrade(const HttpRequest& request);

 private:
  struct Endpoint;
  static const std::vector<Endpoint>& endpoints();
  HttpResponse route(const HttpRequest& request, const Target& target);

  // One handler per endpoint (see endpoints() in router.cpp); `id` is the {id} segment.
  HttpResponse getHealth(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse getPresets(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse getSchema(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse getControllers(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse getStats(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse listSessions(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse createSession(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse upgradeRequired(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse describeSession(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse deleteSession(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse getCommands(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse getSamples(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse exportSession(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse replaySession(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse pauseSession(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse resumeSession(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse stopSession(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse patchGains(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse setDisturbance(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse listStudies(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse createStudy(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse describeStudy(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse getStudyResults(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse cancelStudy(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse deleteStudy(const HttpRequest&, const Target&, const std::string& id);
  HttpResponse startStudyRunSession(const HttpRequest&, const Target&, const std::string& id);

  engine::SessionManager& sessions_;
  AccessConfig access_;
  StaticFiles files_;
};

}  // namespace amsim::net
