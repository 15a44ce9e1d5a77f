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

HttpResponse methodNotAllowed(const std::string& method, const std::string& path, const std::string& allow) {
  HttpResponse r = errorResponse(405, "method_not_allowed",
                                 method + " is not allowed on " + path + " (allowed: " + allow + ")");
  r.headers.emplace_back("Allow", allow);
  return r;
}

}  // namespace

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

HttpResponse Router::handle(const HttpRequest& request) {
  try {
    const Target target = parseTarget(request.target);
    if (target.path == "/api" || target.path.rfind("/api/", 0) == 0) {
      checkAccess(access_, request, target);
      return route(request, target);
    }
    if (target.path == "/metrics") {
      checkAccess(access_, request, target);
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

}  // namespace amsim::net
