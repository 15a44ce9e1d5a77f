#include "server/net/router.hpp"

#include "server/engine/api_error.hpp"
#include "server/io/result_json.hpp"
#include "server/io/scenario_json.hpp"
#include "server/net/json_body.hpp"
#include "server/net/metrics_text.hpp"

#include <cmath>
#include <set>

namespace amsim::net {

using engine::ApiError;
using nlohmann::json;

namespace {

std::string percentDecode(const std::string& in) {
  std::string out;
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (in[i] == '+') {
      out += ' ';
    } else if (in[i] == '%') {
      if (i + 2 >= in.size() || !std::isxdigit(static_cast<unsigned char>(in[i + 1])) ||
          !std::isxdigit(static_cast<unsigned char>(in[i + 2])))
        throw ApiError(400, "invalid_query", "malformed percent-encoding in the request target", "");
      out += static_cast<char>(std::stoi(in.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += in[i];
    }
  }
  return out;
}

std::vector<std::string> splitPath(const std::string& path) {
  std::vector<std::string> parts;
  std::size_t start = 1;
  while (start <= path.size()) {
    std::size_t end = path.find('/', start);
    if (end == std::string::npos) end = path.size();
    if (end > start) parts.push_back(path.substr(start, end - start));
    start = end + 1;
  }
  return parts;
}

HttpResponse methodNotAllowed(const std::string& method, const std::string& path, const std::string& allow) {
  HttpResponse r = errorResponse(405, "method_not_allowed",
                                 method + " is not allowed on " + path + " (allowed: " + allow + ")");
  r.headers.emplace_back("Allow", allow);
  return r;
}

double queryNumber(const Target& t, const std::string& key, double fallback) {
  auto it = t.query.find(key);
  if (it == t.query.end()) return fallback;
  try {
    std::size_t used = 0;
    const double v = std::stod(it->second, &used);
    if (used != it->second.size() || !std::isfinite(v)) throw std::invalid_argument(key);
    return v;
  } catch (const std::exception&) {
    throw ApiError(400, "invalid_query", key + " must be a finite number, got '" + it->second + "'", key);
  }
}

void rejectUnknownQuery(const Target& t, const std::set<std::string>& known) {
  for (const auto& [k, v] : t.query)
    if (k != "token" && !known.count(k))
      throw ApiError(400, "unknown_query", "unknown query parameter '" + k + "'", k);
}

bool equalConstantTime(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

// "http://host:port" -> "host:port" (lower case); "" when it is not of that form.
std::string originHost(const std::string& origin) {
  const auto scheme_end = origin.find("://");
  if (scheme_end == std::string::npos) return "";
  std::string host = origin.substr(scheme_end + 3);
  for (auto& c : host) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return host;
}

}  // namespace

Target parseTarget(const std::string& target) {
  Target t;
  const auto q = target.find('?');
  t.path = percentDecode(target.substr(0, q));
  if (t.path.empty() || t.path[0] != '/')
    throw ApiError(400, "invalid_target", "the request target must be an absolute path", "");
  if (q == std::string::npos) return t;
  const std::string query = target.substr(q + 1);
  std::size_t start = 0;
  while (start <= query.size()) {
    std::size_t end = query.find('&', start);
    if (end == std::string::npos) end = query.size();
    const std::string pair = query.substr(start, end - start);
    if (!pair.empty()) {
      const auto eq = pair.find('=');
      t.query[percentDecode(pair.substr(0, eq))] = eq == std::string::npos ? "" : percentDecode(pair.substr(eq + 1));
    }
    start = end + 1;
  }
  return t;
}

HttpResponse errorResponse(int status, const std::string& code, const std::string& message,
                           const std::string& path) {
  return jsonResponse(status, engine::errorJson(code, message, path));
}

HttpResponse jsonResponse(int status, const json& body) {
  HttpResponse r;
  r.status = status;
  r.body = engine::toText(body);
  return r;
}

Router::Router(engine::SessionManager& sessions, AccessConfig access, StaticFiles files)
    : sessions_(sessions), access_(std::move(access)), files_(std::move(files)) {}

void Router::checkAccess(const HttpRequest& request, const Target& target) const {
  if (!access_.token.empty()) {
    std::string given;
    if (const std::string* auth = request.header("authorization")) {
      if (auth->rfind("Bearer ", 0) == 0) given = auth->substr(7);
    }
    if (given.empty()) {
      auto it = target.query.find("token");
      if (it != target.query.end()) given = it->second;
    }
    if (given.empty())
      throw ApiError(401, "unauthorized",
                     "this server requires a token: send 'Authorization: Bearer <token>' or ?token=<token>", "token");
    if (!equalConstantTime(given, access_.token))
      throw ApiError(401, "unauthorized", "the token is not valid", "token");
  }
  // Browsers send Origin; only the server's own origin (and configured ones) may drive it.
  if (const std::string* origin = request.header("origin")) {
    bool allowed = false;
    for (const auto& o : access_.allowed_origins) allowed = allowed || o == *origin || o == "*";
    const std::string* host = request.header("host");
    if (!allowed && host) {
      std::string h = *host;
      for (auto& c : h) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      allowed = originHost(*origin) == h;
    }
    if (!allowed)
      throw ApiError(403, "forbidden_origin", "requests from origin '" + *origin + "' are not allowed", "origin");
  }
}

HttpResponse Router::handle(const HttpRequest& request) {
  try {
    const Target target = parseTarget(request.target);
    if (target.path == "/api" || target.path.rfind("/api/", 0) == 0) {
      checkAccess(request, target);
      return route(request, target);
    }
    if (target.path == "/metrics") {
      checkAccess(request, target);
      if (request.method != "GET" && request.method != "HEAD")
        return methodNotAllowed(request.method, target.path, "GET, HEAD");
      HttpResponse r;
      r.content_type = "text/plain; version=0.0.4; charset=utf-8";
      r.body = prometheusMetrics(sessions_);
      return r;
    }
    if (request.method != "GET" && request.method != "HEAD")
      return methodNotAllowed(request.method, target.path, "GET, HEAD");
    if (auto file = files_.serve(target.path)) return *file;
    return errorResponse(404, "not_found", "no file at " + target.path, "");
  } catch (const ApiError& e) {
    return errorResponse(e.status(), e.code(), e.what(), e.path());
  } catch (const io::FieldError& e) {
    return errorResponse(400, e.code(), e.what(), e.path());
  } catch (const json::exception& e) {
    return errorResponse(400, "invalid_type", std::string("wrong JSON type: ") + e.what(), "");
  } catch (const std::exception& e) {
    return errorResponse(500, "internal_error", e.what(), "");
  }
}

HttpResponse Router::route(const HttpRequest& req, const Target& target) {
  const auto parts = splitPath(target.path);  // parts[0] == "api"
  const std::string& m = req.method;
  auto only = [&](const char* method) {
    if (m != method) throw ApiError(405, "method_not_allowed", m + " is not allowed on " + target.path + " (allowed: " + method + ")");
  };
  if (parts.size() == 2) {
    const std::string& what = parts[1];
    if (what == "health") {
      if (m != "GET") return methodNotAllowed(m, target.path, "GET");
      return jsonResponse(200, sessions_.health());
    }
    if (what == "presets") {
      if (m != "GET") return methodNotAllowed(m, target.path, "GET");
      json list = json::array();
      for (const auto& name : io::presetNames())
        list.push_back({{"name", name},
                        {"description", io::presetDescription(name)},
                        {"scenario", io::scenarioToJson(io::presetScenario(name))}});
      return jsonResponse(200, {{"presets", list}});
    }
    if (what == "schema") {
      if (m != "GET") return methodNotAllowed(m, target.path, "GET");
      return jsonResponse(200, io::scenarioSchema());
    }
    if (what == "controllers") {
      if (m != "GET") return methodNotAllowed(m, target.path, "GET");
      return jsonResponse(200, io::controllersJson());
    }
    if (what == "stats") {
      if (m != "GET") return methodNotAllowed(m, target.path, "GET");
      return jsonResponse(200, sessions_.stats());
    }
    if (what == "sessions") {
      if (m == "GET") return jsonResponse(200, sessions_.list());
      if (m == "POST") {
        auto session = sessions_.create(parseJsonBody(req.body));
        HttpResponse r = jsonResponse(201, session->describe());
        r.headers.emplace_back("Location", "/api/sessions/" + session->id());
        return r;
      }
      return methodNotAllowed(m, target.path, "GET, POST");
    }
    if (what == "ws") {
      only("GET");
      throw ApiError(426, "upgrade_required", "/api/ws is a WebSocket endpoint", "");
    }
  }
  if (parts.size() >= 3 && parts[1] == "sessions") return sessionRoute(req, target, parts);
  return errorResponse(404, "not_found", "no API endpoint at " + target.path, "");
}

HttpResponse Router::sessionRoute(const HttpRequest& req, const Target& target,
                                  const std::vector<std::string>& parts) {
  const std::string& m = req.method;
  const std::string& id = parts[2];
  // Reading, exporting, replaying and deleting work for live and archived runs alike.
  if (parts.size() == 3) {
    if (m == "GET") return jsonResponse(200, sessions_.describe(id));
    if (m == "DELETE") {
      sessions_.remove(id);
      return jsonResponse(200, {{"id", id}, {"deleted", true}});
    }
    return methodNotAllowed(m, target.path, "GET, DELETE");
  }
  if (parts.size() != 4) return errorResponse(404, "not_found", "no API endpoint at " + target.path, "");
  const std::string& action = parts[3];
  if (action == "commands") {
    if (m != "GET") return methodNotAllowed(m, target.path, "GET");
    return jsonResponse(200, sessions_.commandLog(id));
  }
  if (action == "samples") {
    if (m != "GET") return methodNotAllowed(m, target.path, "GET");
    rejectUnknownQuery(target, {"from", "to", "every", "format", "source"});
    engine::SampleQuery q;
    q.from = queryNumber(target, "from", q.from);
    q.to = queryNumber(target, "to", q.to);
    const double every = queryNumber(target, "every", 1.0);
    if (every < 1.0 || every != std::floor(every) || every > 1e9)
      throw ApiError(400, "invalid_query", "every must be a positive integer (every Nth retained sample)", "every");
    q.every = static_cast<std::uint64_t>(every);
    if (auto it = target.query.find("format"); it != target.query.end()) {
      if (it->second == "csv") q.csv = true;
      else if (it->second != "json")
        throw ApiError(400, "invalid_query", "format must be json or csv, got '" + it->second + "'", "format");
    }
    if (auto it = target.query.find("source"); it != target.query.end()) {
      if (it->second == "archive") q.full_archive = true;
      else if (it->second != "history")
        throw ApiError(400, "invalid_query", "source must be history or archive, got '" + it->second + "'", "source");
    }
    HttpResponse r;
    r.body = sessions_.samples(id, q);
    if (q.csv) {
      r.content_type = "text/csv; charset=utf-8";
      r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + id + ".csv\"");
    }
    return r;
  }
  if (action == "export") {
    if (m != "GET") return methodNotAllowed(m, target.path, "GET");
    rejectUnknownQuery(target, {});
    HttpResponse r = jsonResponse(200, sessions_.exportRun(id));
    r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + id + ".json\"");
    return r;
  }
  if (action == "replay") {
    if (m != "POST") return methodNotAllowed(m, target.path, "POST");
    const json overrides = req.body.empty() ? json::object() : parseJsonBody(req.body);
    auto replayed = sessions_.replay(id, overrides);
    HttpResponse r = jsonResponse(201, replayed->describe());
    r.headers.emplace_back("Location", "/api/sessions/" + replayed->id());
    return r;
  }
  if (action == "stream")
    return errorResponse(426, "upgrade_required", "/stream is a WebSocket endpoint", "");

  auto session = sessions_.get(id);  // 404 for unknown ids, 409 for archived runs
  if (action == "pause" || action == "resume" || action == "stop") {
    if (m != "POST") return methodNotAllowed(m, target.path, "POST");
    json command;
    if (action == "pause") command = session->pause();
    else if (action == "stop") command = session->stop();
    else {
      command = session->resume();
      sessions_.wake(session);
    }
    return jsonResponse(200, {{"id", session->id()}, {"state", engine::stateName(session->state())}, {"command", command}});
  }
  if (action == "gains") {
    if (m != "PATCH") return methodNotAllowed(m, target.path, "PATCH");
    const json patch = parseJsonBody(req.body);
    return jsonResponse(200, {{"id", session->id()}, {"command", session->patchGains(patch)}});
  }
  if (action == "disturbance") {
    if (m != "PATCH" && m != "PUT") return methodNotAllowed(m, target.path, "PATCH, PUT");
    json body = parseJsonBody(req.body);
    if (body.is_object()) {
      if (body.size() != 1 || !body.contains("disturbance"))
        throw ApiError(400, "invalid_type",
                       "the body must be an array of disturbance terms or {\"disturbance\": [...]}", "disturbance");
      body = body["disturbance"];
    }
    return jsonResponse(200, {{"id", session->id()}, {"command", session->patchDisturbance(body)}});
  }
  return errorResponse(404, "not_found", "no API endpoint at " + target.path, "");
}

std::variant<WsTarget, HttpResponse> Router::resolveUpgrade(const HttpRequest& request) {
  try {
    const Target target = parseTarget(request.target);
    checkAccess(request, target);
    if (target.path == "/api/ws") {
      rejectUnknownQuery(target, {});
      return WsTarget{WsTarget::Kind::kControl, "", 0.0};
    }
    const auto parts = splitPath(target.path);
    if (parts.size() == 4 && parts[0] == "api" && parts[1] == "sessions" && parts[3] == "stream") {
      rejectUnknownQuery(target, {"hz"});
      auto session = sessions_.get(parts[2]);
      const double hz = queryNumber(target, "hz", 0.0);
      if (target.query.count("hz") && !(hz > 0.0 && hz <= 100000.0))
        throw ApiError(400, "invalid_query", "hz must be in (0, 100000]", "hz");
      return WsTarget{WsTarget::Kind::kStream, session->id(), hz};
    }
    return errorResponse(404, "not_found", "no WebSocket endpoint at " + target.path, "");
  } catch (const ApiError& e) {
    return errorResponse(e.status(), e.code(), e.what(), e.path());
  } catch (const std::exception& e) {
    return errorResponse(500, "internal_error", e.what(), "");
  }
}

}  // namespace amsim::net
