#include "server/net/router.hpp"

#include "server/engine/stream_rate.hpp"
#include "server/io/controller_catalog.hpp"
#include "server/io/json_text.hpp"
#include "server/io/mcap_export.hpp"
#include "server/io/result_json.hpp"
#include "server/io/sample_set.hpp"
#include "server/io/scenario_json.hpp"
#include "server/net/api_error.hpp"
#include "server/net/json_body.hpp"
#include "server/net/metrics_text.hpp"
#include "server/net/session_list_params.hpp"

#include <algorithm>
#include <cmath>
#include <set>

namespace amsim::net {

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
        throw HttpError(400, "invalid_query", "malformed percent-encoding in the request target", "");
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
    throw HttpError(400, "invalid_query", key + " must be a finite number, got '" + it->second + "'", key);
  }
}

void rejectUnknownQuery(const Target& t, const std::set<std::string>& known) {
  for (const auto& [k, v] : t.query)
    if (k != "token" && !known.count(k))
      throw HttpError(400, "unknown_query", "unknown query parameter '" + k + "'", k);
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
    throw HttpError(400, "invalid_target", "the request target must be an absolute path", "");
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
  return jsonResponse(status, errorJson(code, message, path));
}

HttpResponse errorResponse(const Error& e) { return jsonResponse(httpStatus(e), errorJson(e)); }

HttpResponse errorResponseForCurrentException() {
  ErrorReply reply = errorReplyForCurrentException();
  return jsonResponse(reply.status, reply.body);
}

HttpResponse jsonResponse(int status, const json& body) {
  HttpResponse r;
  r.status = status;
  r.body = io::toText(body);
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
      throw HttpError(401, "unauthorized",
                      "this server requires a token: send 'Authorization: Bearer <token>' or ?token=<token>", "token");
    if (!equalConstantTime(given, access_.token))
      throw HttpError(401, "unauthorized", "the token is not valid", "token");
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
      throw HttpError(403, "forbidden_origin", "requests from origin '" + *origin + "' are not allowed", "origin");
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
    if (target.path == "/foxglove")
      return errorResponse(426, "upgrade_required",
                           "/foxglove is the Foxglove WebSocket endpoint (ws://host:port/foxglove?session=ID)", "");
    if (request.method != "GET" && request.method != "HEAD")
      return methodNotAllowed(request.method, target.path, "GET, HEAD");
    if (auto file = files_.serve(target.path)) return *file;
    return errorResponse(404, "not_found", "no file at " + target.path, "");
  } catch (...) {
    return errorResponseForCurrentException();
  }
}

// The API's endpoints: a path pattern ("{id}" matches one segment), a method and what
// answers it. A path that matches a pattern but not its method gets 405 with the methods
// the pattern has in Allow; a path that matches none gets 404.
struct Router::Endpoint {
  std::string_view pattern;
  std::string_view method;  // "" = any method (the handler decides)
  HttpResponse (Router::*handler)(const HttpRequest&, const Target&, const std::string& id);
};

const std::vector<Router::Endpoint>& Router::endpoints() {
  static const std::vector<Endpoint> table = {
      {"/api/health", "GET", &Router::getHealth},
      {"/api/presets", "GET", &Router::getPresets},
      {"/api/schema", "GET", &Router::getSchema},
      {"/api/controllers", "GET", &Router::getControllers},
      {"/api/stats", "GET", &Router::getStats},
      {"/api/sessions", "GET", &Router::listSessions},
      {"/api/sessions", "POST", &Router::createSession},
      {"/api/ws", "GET", &Router::upgradeRequired},
      {"/api/sessions/{id}", "GET", &Router::describeSession},
      {"/api/sessions/{id}", "DELETE", &Router::deleteSession},
      {"/api/sessions/{id}/commands", "GET", &Router::getCommands},
      {"/api/sessions/{id}/samples", "GET", &Router::getSamples},
      {"/api/sessions/{id}/export", "GET", &Router::exportSession},
      {"/api/sessions/{id}/replay", "POST", &Router::replaySession},
      {"/api/sessions/{id}/stream", "", &Router::upgradeRequired},
      {"/api/sessions/{id}/pause", "POST", &Router::pauseSession},
      {"/api/sessions/{id}/resume", "POST", &Router::resumeSession},
      {"/api/sessions/{id}/stop", "POST", &Router::stopSession},
      {"/api/sessions/{id}/gains", "PATCH", &Router::patchGains},
      {"/api/sessions/{id}/disturbance", "PATCH", &Router::setDisturbance},
      {"/api/sessions/{id}/disturbance", "PUT", &Router::setDisturbance},
      {"/api/studies", "GET", &Router::listStudies},
      {"/api/studies", "POST", &Router::createStudy},
      {"/api/studies/{id}", "GET", &Router::describeStudy},
      {"/api/studies/{id}", "DELETE", &Router::deleteStudy},
      {"/api/studies/{id}/results", "GET", &Router::getStudyResults},
      {"/api/studies/{id}/cancel", "POST", &Router::cancelStudy},
      {"/api/studies/{id}/runs/{run}/session", "POST", &Router::startStudyRunSession},
  };
  return table;
}

namespace {

// Whether `parts` (a path split at '/') matches `pattern`; the "{id}" segment's value goes
// to `id`. Any other "{...}" segment matches one segment; its handler reads it from the path.
bool matches(std::string_view pattern, const std::vector<std::string>& parts, std::string& id) {
  std::size_t i = 0;
  std::size_t start = 1;
  while (start <= pattern.size()) {
    std::size_t end = pattern.find('/', start);
    if (end == std::string_view::npos) end = pattern.size();
    const std::string_view segment = pattern.substr(start, end - start);
    if (i >= parts.size()) return false;
    if (segment == "{id}") id = parts[i];
    else if (segment.empty() || segment.front() != '{') {
      if (segment != parts[i]) return false;
    }
    ++i;
    start = end + 1;
  }
  return i == parts.size();
}

}  // namespace

HttpResponse Router::route(const HttpRequest& req, const Target& target) {
  const auto parts = splitPath(target.path);
  std::string allow;
  for (const Endpoint& e : endpoints()) {
    std::string id;
    if (!matches(e.pattern, parts, id)) continue;
    if (e.method.empty() || e.method == req.method) return (this->*e.handler)(req, target, id);
    if (!allow.empty()) allow += ", ";
    allow += e.method;
  }
  if (!allow.empty()) return methodNotAllowed(req.method, target.path, allow);
  return errorResponse(404, "not_found", "no API endpoint at " + target.path, "");
}

HttpResponse Router::getHealth(const HttpRequest&, const Target&, const std::string&) {
  return jsonResponse(200, sessions_.health());
}

HttpResponse Router::getPresets(const HttpRequest&, const Target&, const std::string&) {
  json list = json::array();
  for (const auto& name : io::presetNames())
    list.push_back({{"name", name},
                    {"description", io::presetDescription(name)},
                    {"scenario", io::scenarioToJson(io::presetScenario(name))}});
  return jsonResponse(200, {{"presets", list}});
}

HttpResponse Router::getSchema(const HttpRequest&, const Target&, const std::string&) {
  return jsonResponse(200, io::scenarioSchema());
}

HttpResponse Router::getControllers(const HttpRequest&, const Target&, const std::string&) {
  return jsonResponse(200, io::controllersJson());
}

HttpResponse Router::getStats(const HttpRequest&, const Target&, const std::string&) {
  return jsonResponse(200, sessions_.stats());
}

HttpResponse Router::listSessions(const HttpRequest&, const Target& target, const std::string&) {
  return jsonResponse(200, sessions_.list(parseSessionListParams(target.query)));
}

HttpResponse Router::createSession(const HttpRequest& req, const Target&, const std::string&) {
  auto session = sessions_.create(parseJsonBody(req.body));
  HttpResponse r = jsonResponse(201, session->describe());
  r.headers.emplace_back("Location", "/api/sessions/" + session->id());
  return r;
}

HttpResponse Router::upgradeRequired(const HttpRequest&, const Target& target, const std::string&) {
  const std::string endpoint = target.path == "/api/ws" ? target.path : "/stream";
  return errorResponse(426, "upgrade_required", endpoint + " is a WebSocket endpoint", "");
}

// Reading, exporting, replaying and deleting work for live and archived runs alike.
HttpResponse Router::describeSession(const HttpRequest&, const Target&, const std::string& id) {
  return jsonResponse(200, sessions_.describe(id));
}

HttpResponse Router::deleteSession(const HttpRequest&, const Target&, const std::string& id) {
  sessions_.remove(id);
  return jsonResponse(200, {{"id", id}, {"deleted", true}});
}

HttpResponse Router::getCommands(const HttpRequest&, const Target&, const std::string& id) {
  return jsonResponse(200, sessions_.commandLog(id));
}

HttpResponse Router::getSamples(const HttpRequest&, const Target& target, const std::string& id) {
  rejectUnknownQuery(target, {"from", "to", "every", "format", "source"});
  engine::SampleQuery q;
  q.from = queryNumber(target, "from", q.from);
  q.to = queryNumber(target, "to", q.to);
  const double every = queryNumber(target, "every", 1.0);
  if (every < 1.0 || every != std::floor(every) || every > 1e9)
    throw HttpError(400, "invalid_query", "every must be a positive integer (every Nth retained sample)", "every");
  q.every = static_cast<std::uint64_t>(every);
  bool csv = false;
  if (auto it = target.query.find("format"); it != target.query.end()) {
    if (it->second == "csv") csv = true;
    else if (it->second != "json")
      throw HttpError(400, "invalid_query", "format must be json or csv, got '" + it->second + "'", "format");
  }
  if (auto it = target.query.find("source"); it != target.query.end()) {
    if (it->second == "archive") q.full_archive = true;
    else if (it->second != "history")
      throw HttpError(400, "invalid_query", "source must be history or archive, got '" + it->second + "'", "source");
  }
  const io::SampleSet set = sessions_.samples(id, q);
  if (!csv) return jsonResponse(200, io::sampleSetToJson(id, set));
  HttpResponse r;
  r.body = io::sampleSetToCsv(set);
  r.content_type = "text/csv; charset=utf-8";
  r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + id + ".csv\"");
  return r;
}

HttpResponse Router::exportSession(const HttpRequest&, const Target& target, const std::string& id) {
  rejectUnknownQuery(target, {"format"});
  const auto format = target.query.find("format");
  if (format != target.query.end() && format->second != "json" && format->second != "mcap")
    throw HttpError(400, "invalid_query", "format must be json or mcap, got '" + format->second + "'", "format");
  if (format != target.query.end() && format->second == "mcap") {
    engine::SampleQuery all;
    all.full_archive = sessions_.archive() != nullptr;
    HttpResponse r;
    r.content_type = "application/octet-stream";
    r.body = io::runToMcap(sessions_.describe(id), sessions_.commandLog(id)["commands"], sessions_.samples(id, all));
    r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + id + ".mcap\"");
    return r;
  }
  HttpResponse r = jsonResponse(200, sessions_.exportRun(id));
  r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + id + ".json\"");
  return r;
}

HttpResponse Router::replaySession(const HttpRequest& req, const Target&, const std::string& id) {
  const json overrides = req.body.empty() ? json::object() : parseJsonBody(req.body);
  auto replayed = sessions_.replay(id, overrides);
  HttpResponse r = jsonResponse(201, replayed->describe());
  r.headers.emplace_back("Location", "/api/sessions/" + replayed->id());
  return r;
}

namespace {

// {"id", "state", "command"}: what pause, resume and stop answer.
HttpResponse lifecycleReply(const engine::Session& session, json command) {
  return jsonResponse(200, {{"id", session.id()}, {"state", engine::stateName(session.state())}, {"command", std::move(command)}});
}

}  // namespace

// Controlling needs a live session: get() answers 404 for unknown ids, 409 for archived runs.
HttpResponse Router::pauseSession(const HttpRequest&, const Target&, const std::string& id) {
  auto session = sessions_.get(id);
  return lifecycleReply(*session, session->pause());
}

HttpResponse Router::resumeSession(const HttpRequest&, const Target&, const std::string& id) {
  auto session = sessions_.get(id);
  return lifecycleReply(*session, session->resume());
}

HttpResponse Router::stopSession(const HttpRequest&, const Target&, const std::string& id) {
  auto session = sessions_.get(id);
  return lifecycleReply(*session, session->stop());
}

HttpResponse Router::patchGains(const HttpRequest& req, const Target&, const std::string& id) {
  auto session = sessions_.get(id);
  const json patch = parseJsonBody(req.body);
  return jsonResponse(200, {{"id", session->id()}, {"command", session->patchGains(patch)}});
}

HttpResponse Router::setDisturbance(const HttpRequest& req, const Target&, const std::string& id) {
  auto session = sessions_.get(id);
  json body = parseJsonBody(req.body);
  if (body.is_object()) {
    if (body.size() != 1 || !body.contains("disturbance"))
      throw fieldError("disturbance", "the body must be an array of disturbance terms or {\"disturbance\": [...]}",
                       "invalid_type");
    body = body["disturbance"];
  }
  return jsonResponse(200, {{"id", session->id()}, {"command", session->patchDisturbance(body)}});
}

// ---- studies ---------------------------------------------------------------------------

HttpResponse Router::listStudies(const HttpRequest&, const Target& target, const std::string&) {
  rejectUnknownQuery(target, {});
  return jsonResponse(200, sessions_.studies().list());
}

HttpResponse Router::createStudy(const HttpRequest& req, const Target&, const std::string&) {
  const json study = sessions_.studies().create(parseJsonBody(req.body));
  HttpResponse r = jsonResponse(201, study);
  r.headers.emplace_back("Location", "/api/studies/" + study["id"].get<std::string>());
  return r;
}

HttpResponse Router::describeStudy(const HttpRequest&, const Target&, const std::string& id) {
  return jsonResponse(200, sessions_.studies().describe(id));
}

HttpResponse Router::getStudyResults(const HttpRequest&, const Target& target, const std::string& id) {
  rejectUnknownQuery(target, {"format"});
  bool csv = false;
  if (auto it = target.query.find("format"); it != target.query.end()) {
    if (it->second == "csv") csv = true;
    else if (it->second != "json")
      throw HttpError(400, "invalid_query", "format must be json or csv, got '" + it->second + "'", "format");
  }
  engine::StudyResults results = sessions_.studies().results(id);
  if (csv) {
    HttpResponse r;
    r.body = std::move(results.csv);
    r.content_type = "text/csv; charset=utf-8";
    r.headers.emplace_back("Content-Disposition", "attachment; filename=\"study-" + id + ".csv\"");
    return r;
  }
  // Numbers as JSON numbers, empty cells null, status and controller as strings.
  json rows = json::array();
  for (const auto& fields : results.rows) {
    json row = json::array();
    for (std::size_t k = 0; k < fields.size(); ++k) {
      const std::string& f = fields[k];
      const std::string& column = k < results.columns.size() ? results.columns[k] : std::string();
      if (f.empty()) row.push_back(nullptr);
      else if (column == "controller" || column == "status" || column == "convergence.worst") row.push_back(f);
      else if (column == "converged") row.push_back(f == "true");
      else row.push_back(json::parse(f, nullptr, false).is_discarded() ? json(f) : json::parse(f));
    }
    rows.push_back(std::move(row));
  }
  return jsonResponse(200, {{"spec_hash", results.spec_hash}, {"columns", results.columns}, {"rows", rows}});
}

HttpResponse Router::cancelStudy(const HttpRequest&, const Target&, const std::string& id) {
  return jsonResponse(200, sessions_.studies().cancel(id));
}

HttpResponse Router::deleteStudy(const HttpRequest&, const Target&, const std::string& id) {
  sessions_.studies().remove(id);
  HttpResponse r;
  r.status = 204;
  r.content_type.clear();
  return r;
}

HttpResponse Router::startStudyRunSession(const HttpRequest& req, const Target& target, const std::string& id) {
  const std::string run = splitPath(target.path)[4];  // /api/studies/{id}/runs/{run}/session
  const json body = req.body.empty() ? json::object() : parseJsonBody(req.body);
  const json session = sessions_.studies().startRunSession(id, run, body);
  HttpResponse r = jsonResponse(201, session);
  r.headers.emplace_back("Location", "/api/sessions/" + session["id"].get<std::string>());
  return r;
}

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
    checkAccess(request, target);
    if (target.path == "/api/ws") {
      rejectUnknownQuery(target, {});
      return WsTarget{WsTarget::Kind::kControl, "", 0.0, ""};
    }
    if (target.path == "/foxglove") {
      rejectUnknownQuery(target, {"session", "hz"});
      WsTarget fox{WsTarget::Kind::kFoxglove, "", 0.0, foxgloveSubprotocol(request)};
      if (target.query.count("session")) fox.session = sessions_.get(target.query.at("session"))->id();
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
