// net::Router as the pure function it is: a request in, a response out, no sockets. Routing
// (404, 405 with Allow), the access check (token, Origin), target parsing, the one
// exception -> reply rule, and WebSocket upgrade resolution.
#include "server/engine/run_options.hpp"
#include "server/engine/session_manager.hpp"
#include "server/net/api_error.hpp"
#include "server/net/router.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

namespace amsim::net {
namespace {

using nlohmann::json;

struct RouterFixture : ::testing::Test {
  explicit RouterFixture(AccessConfig access = {}) {
    engine::EngineConfig config;
    config.max_sessions = 4;
    config.pool.workers = 1;
    sessions = std::make_unique<engine::SessionManager>(config, nullptr);
    router = std::make_unique<Router>(*sessions, std::move(access), StaticFiles("/nonexistent"));
  }

  HttpResponse send(const std::string& method, const std::string& target, const std::string& body = "",
                    std::map<std::string, std::string> headers = {}) {
    HttpRequest request;
    request.method = method;
    request.target = target;
    request.body = body;
    request.headers = std::move(headers);
    return router->handle(request);
  }

  std::unique_ptr<engine::SessionManager> sessions;
  std::unique_ptr<Router> router;
};

std::string errorCode(const HttpResponse& r) { return json::parse(r.body).at("error").at("code").get<std::string>(); }

std::string header(const HttpResponse& r, const std::string& name) {
  for (const auto& [k, v] : r.headers)
    if (k == name) return v;
  return "";
}

TEST_F(RouterFixture, HealthAnswersOkAsJson) {
  const HttpResponse r = send("GET", "/api/health");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.content_type, "application/json");
  EXPECT_EQ(json::parse(r.body).at("status"), "ok");
}

TEST_F(RouterFixture, AnUnknownEndpointIs404AndAWrongMethod405WithAllow) {
  const HttpResponse missing = send("GET", "/api/nothing-here");
  EXPECT_EQ(missing.status, 404);
  EXPECT_EQ(errorCode(missing), "not_found");

  const HttpResponse wrong = send("DELETE", "/api/sessions");
  EXPECT_EQ(wrong.status, 405);
  EXPECT_EQ(errorCode(wrong), "method_not_allowed");
  EXPECT_EQ(header(wrong, "Allow"), "GET, POST");
}

TEST_F(RouterFixture, AnUnknownSessionIs404) {
  const HttpResponse r = send("GET", "/api/sessions/no-such-session");
  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(errorCode(r), "unknown_session");
}

TEST_F(RouterFixture, BadBodiesAndTargetsAre400) {
  EXPECT_EQ(send("POST", "/api/sessions", "{not json").status, 400);
  const HttpResponse bad_field = send("POST", "/api/sessions", R"({"scenario": {"dt": "small"}})");
  EXPECT_EQ(bad_field.status, 400);
  EXPECT_EQ(json::parse(bad_field.body).at("error").at("path"), "scenario.dt");
  const HttpResponse bad_target = send("GET", "/api/health?x=%zz");
  EXPECT_EQ(bad_target.status, 400);
  EXPECT_EQ(errorCode(bad_target), "invalid_query");
}

std::string modelText(const std::string& name) {
  std::ifstream in(std::string(AMSIM_MODELS_DIR) + "/" + name);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

// The server reads no file a client names; it runs any URDF vehicle given as text, but
// an external law only on the closed form's vehicle (its wire formats have 8 coordinates).
TEST_F(RouterFixture, ASessionTakesAUrdfAsTextAndRefusesWhatItCannotRun) {
  const HttpResponse path = send("POST", "/api/sessions", R"({"scenario": {"model": {"urdf": "/etc/passwd"}}})");
  EXPECT_EQ(path.status, 400);
  EXPECT_EQ(json::parse(path.body).at("error").at("path"), "scenario.model.urdf");
  EXPECT_NE(json::parse(path.body).at("error").at("message").get<std::string>().find("model.urdf_text"), std::string::npos);

  const json arm = {{"scenario", {{"model", {{"urdf_text", modelText("arm3_pyp.urdf")}}}}}};
  const engine::SessionSpec arm_spec = engine::parseSessionSpec(arm, engine::ServerDefaults{});
  EXPECT_EQ(arm_spec.scenario->coordinates(), 9);

  json external = arm;
  external["scenario"]["controller"] = {{"type", "external"}};
  const HttpResponse refused = send("POST", "/api/sessions", external.dump());
  EXPECT_EQ(refused.status, 400);
  const json error = json::parse(refused.body).at("error");
  EXPECT_EQ(error.at("path"), "scenario.model.urdf_text");
  EXPECT_EQ(error.at("code"), "unsupported_model");
  EXPECT_NE(error.at("message").get<std::string>().find(
                "a vehicle with 3 arm coordinates is not supported by an external controller on the server yet"),
            std::string::npos)
      << error;

  const json paper = {{"scenario", {{"model", {{"urdf_text", modelText("paper.urdf")}}}}}};
  const engine::SessionSpec spec = engine::parseSessionSpec(paper, engine::ServerDefaults{});
  ASSERT_TRUE(spec.scenario->urdf);
  EXPECT_TRUE(spec.scenario->urdf->closed_form);
  EXPECT_EQ(spec.scenario->model.links[1].length, 0.015);
}

TEST_F(RouterFixture, TheFoxgloveEndpointWantsAnUpgrade) { EXPECT_EQ(send("GET", "/foxglove").status, 426); }

TEST_F(RouterFixture, TheControllerCatalogueListsEveryLawAndTheExternalSettings) {
  const HttpResponse r = send("GET", "/api/controllers");
  ASSERT_EQ(r.status, 200);
  const json c = json::parse(r.body);
  ASSERT_EQ(c.size(), 4u);
  EXPECT_EQ(c[3].at("type"), "external");
  EXPECT_EQ(c[3].at("external").at("timeout").at("default"), 5.0);
  EXPECT_EQ(c[3].at("external").at("timeout").at("max"), 3600.0);
  EXPECT_EQ(c[3].at("external").at("sync").at("values"), json({"lockstep", "latest"}));
}

struct GuardedRouter : RouterFixture {
  GuardedRouter() : RouterFixture(AccessConfig{"secret", {"http://allowed.example"}}) {}
};

TEST_F(GuardedRouter, TheTokenIsRequiredByHeaderOrQuery) {
  const HttpResponse none = send("GET", "/api/health");
  EXPECT_EQ(none.status, 401);
  EXPECT_EQ(errorCode(none), "unauthorized");
  EXPECT_EQ(send("GET", "/api/health", "", {{"authorization", "Bearer wrong"}}).status, 401);
  EXPECT_EQ(send("GET", "/api/health", "", {{"authorization", "Bearer secret"}}).status, 200);
  EXPECT_EQ(send("GET", "/api/health?token=secret").status, 200);
  EXPECT_EQ(send("GET", "/metrics").status, 401);
}

TEST_F(GuardedRouter, OnlyTheServersOwnOriginAndConfiguredOnesMayDriveIt) {
  const std::map<std::string, std::string> own = {{"origin", "http://LocalHost:8080"}, {"host", "localhost:8080"}};
  const std::map<std::string, std::string> listed = {{"origin", "http://allowed.example"}, {"host", "x:1"}};
  const std::map<std::string, std::string> foreign = {{"origin", "http://evil.example"}, {"host", "localhost:8080"}};
  EXPECT_EQ(send("GET", "/api/health?token=secret", "", own).status, 200);
  EXPECT_EQ(send("GET", "/api/health?token=secret", "", listed).status, 200);
  const HttpResponse refused = send("GET", "/api/health?token=secret", "", foreign);
  EXPECT_EQ(refused.status, 403);
  EXPECT_EQ(errorCode(refused), "forbidden_origin");
}

TEST_F(RouterFixture, UpgradesResolveToTheirProtocolOrAnErrorResponse) {
  HttpRequest ws;
  ws.method = "GET";
  ws.target = "/api/ws";
  const auto control = router->resolveUpgrade(ws);
  ASSERT_TRUE(std::holds_alternative<WsTarget>(control));
  EXPECT_EQ(std::get<WsTarget>(control).kind, WsTarget::Kind::kControl);

  ws.target = "/api/ws?extra=1";
  const auto unknown_query = router->resolveUpgrade(ws);
  ASSERT_TRUE(std::holds_alternative<HttpResponse>(unknown_query));
  EXPECT_EQ(std::get<HttpResponse>(unknown_query).status, 400);

  ws.target = "/api/sessions/no-such-session/stream";
  const auto no_session = router->resolveUpgrade(ws);
  ASSERT_TRUE(std::holds_alternative<HttpResponse>(no_session));
  EXPECT_EQ(std::get<HttpResponse>(no_session).status, 404);

  ws.target = "/foxglove";  // no Sec-WebSocket-Protocol offered
  const auto no_subprotocol = router->resolveUpgrade(ws);
  ASSERT_TRUE(std::holds_alternative<HttpResponse>(no_subprotocol));
  EXPECT_EQ(std::get<HttpResponse>(no_subprotocol).status, 400);

  ws.headers["sec-websocket-protocol"] = "foxglove.sdk.v1, foxglove.websocket.v1";
  const auto foxglove = router->resolveUpgrade(ws);
  ASSERT_TRUE(std::holds_alternative<WsTarget>(foxglove));
  EXPECT_EQ(std::get<WsTarget>(foxglove).subprotocol, "foxglove.websocket.v1");
}

// The one exception -> reply rule every front end uses.
ErrorReply replyFor(const std::exception_ptr& e) {
  try {
    std::rethrow_exception(e);
  } catch (...) {
    return errorReplyForCurrentException();
  }
}

TEST(ErrorReply, EachExceptionMapsToOneStatusAndCode) {
  const ErrorReply not_found =
      replyFor(std::make_exception_ptr(Error(ErrorKind::kNotFound, "not_found", "gone", "id")));
  EXPECT_EQ(not_found.status, 404);
  EXPECT_EQ(not_found.body, json({{"error", {{"code", "not_found"}, {"message", "gone"}, {"path", "id"}}}}));
  EXPECT_EQ(replyFor(std::make_exception_ptr(HttpError(401, "unauthorized", "no"))).status, 401);
  EXPECT_EQ(replyFor(std::make_exception_ptr(Error(ErrorKind::kLimitReached, "full", "full"))).status, 429);
  EXPECT_EQ(replyFor(std::make_exception_ptr(Error(ErrorKind::kUnavailable, "dds_unavailable", "no DDS"))).status, 503);

  std::exception_ptr type_error;
  try {
    (void)json(1).get<std::string>();
  } catch (...) {
    type_error = std::current_exception();
  }
  const ErrorReply wrong_type = replyFor(type_error);
  EXPECT_EQ(wrong_type.status, 400);
  EXPECT_EQ(wrong_type.body.at("error").at("code"), "invalid_type");

  const ErrorReply internal = replyFor(std::make_exception_ptr(std::runtime_error("boom")));
  EXPECT_EQ(internal.status, 500);
  EXPECT_EQ(internal.body.at("error").at("code"), "internal_error");
  EXPECT_EQ(replyFor(std::make_exception_ptr(42)).status, 500);
}

}  // namespace
}  // namespace amsim::net
