// The HTTP API as a pure function from request to response (plus the access checks and
// target parsing that WebSocket upgrades share). Never throws: client errors become 4xx
// {"error": {"code", "message", "path"}} bodies, anything unexpected a 500.
#pragma once

#include "server/engine/session_manager.hpp"
#include "server/net/http_types.hpp"
#include "server/net/static_files.hpp"

#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace amsim::net {

struct AccessConfig {
  std::string token;                         // empty: no token required
  std::vector<std::string> allowed_origins;  // besides the server's own origin
};

// The path and decoded query parameters of a request target.
struct Target {
  std::string path;
  std::map<std::string, std::string> query;
};
// Throws engine::ApiError 400 on a malformed query.
Target parseTarget(const std::string& target);

HttpResponse errorResponse(int status, const std::string& code, const std::string& message,
                           const std::string& path = "");
HttpResponse jsonResponse(int status, const nlohmann::json& body);

// What a WebSocket upgrade asks for.
struct WsTarget {
  enum class Kind { kStream, kControl } kind;
  std::string session;  // for kStream
  double hz = 0.0;      // for kStream; 0 = the session's stream_hz
};

class Router {
 public:
  Router(engine::SessionManager& sessions, AccessConfig access, StaticFiles files);

  HttpResponse handle(const HttpRequest& request);
  // Checks token and Origin and resolves the target; an HttpResponse means refuse.
  std::variant<WsTarget, HttpResponse> resolveUpgrade(const HttpRequest& request);

 private:
  HttpResponse route(const HttpRequest& request, const Target& target);
  HttpResponse sessionRoute(const HttpRequest& request, const Target& target,
                            const std::vector<std::string>& parts);
  // Throws ApiError 401/403.
  void checkAccess(const HttpRequest& request, const Target& target) const;

  engine::SessionManager& sessions_;
  AccessConfig access_;
  StaticFiles files_;
};

}  // namespace amsim::net
