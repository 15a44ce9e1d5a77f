// engine::SessionManager without a front end, DDS or archive: creation (bad bodies refused,
// the session limit, the oldest ended session evicted to make room), lookup, listing in
// creation order, deletion, and a replay that reproduces a run with a command bit for bit.
// No timing assertions: every wait has a deadline and only a missing outcome fails.
#include "server/engine/session_manager.hpp"

#include "engine_wait.hpp"
#include "sim/core/error.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstring>
#include <string>
#include <vector>

namespace amsim::engine {
namespace {

using nlohmann::json;

EngineConfig smallConfig(std::size_t max_sessions = 100) {
  EngineConfig config;
  config.max_sessions = max_sessions;
  config.pool.workers = 2;
  return config;
}

json fastRun(double duration) {
  return {{"scenario", {{"preset", "paper"}, {"duration", duration}}}, {"mode", "fast"}};
}

// Real time and long: it is still running when the test looks at it.
json longRun() { return {{"scenario", {{"preset", "paper"}, {"duration", 3600}}}, {"mode", "realtime"}}; }

// The Error a call throws (fails the test when it throws none).
template <typename F>
Error errorOf(F&& call) {
  try {
    call();
  } catch (const Error& e) {
    return e;
  }
  ADD_FAILURE() << "no amsim::Error thrown";
  return Error(ErrorKind::kInvalidInput, "none", "none", "");
}

std::vector<std::string> idsOf(const json& listing) {
  std::vector<std::string> ids;
  for (const json& s : listing["sessions"]) ids.push_back(s["id"].get<std::string>());
  return ids;
}

bool sameSample(const sim::Sample& a, const sim::Sample& b) {
  auto same = [](const auto& x, const auto& y) { return std::memcmp(x.data(), y.data(), sizeof(double) * x.size()) == 0; };
  return a.step == b.step && std::memcmp(&a.t, &b.t, sizeof a.t) == 0 && same(a.xi, b.xi) && same(a.xi_dot, b.xi_dot) &&
         same(a.xi_ref, b.xi_ref) && same(a.e, b.e) && same(a.u, b.u) && same(a.f_hat, b.f_hat) && same(a.f, b.f) &&
         same(a.s, b.s) && same(a.c_hat, b.c_hat);
}

TEST(SessionManager, AFastSessionRunsToItsEndAndIsDescribedAndListed) {
  SessionManager manager(smallConfig(), nullptr);
  auto session = manager.create(fastRun(0.02));
  ASSERT_TRUE(waitUntil([&] { return session->state() == SessionState::kFinished; }));
  const json d = manager.describe(session->id());
  EXPECT_EQ(d["id"], session->id());
  EXPECT_EQ(d["state"], "finished");
  EXPECT_EQ(d["steps"].get<std::uint64_t>(), session->scenario().totalSteps());
  EXPECT_EQ(manager.get(session->id()), session);
  EXPECT_EQ(idsOf(manager.list()), std::vector<std::string>{session->id()});
  EXPECT_EQ(manager.commandLog(session->id())["commands"], json::array());
  manager.shutdown();
}

TEST(SessionManager, UnknownIdsAreNotFoundEverywhere) {
  SessionManager manager(smallConfig(), nullptr);
  for (const Error& e : {errorOf([&] { manager.get("nope"); }), errorOf([&] { manager.describe("nope"); }),
                         errorOf([&] { manager.commandLog("nope"); }), errorOf([&] { manager.remove("nope"); }),
                         errorOf([&] { manager.replay("nope", json::object()); })}) {
    EXPECT_EQ(e.kind(), ErrorKind::kNotFound);
    EXPECT_EQ(e.code(), "unknown_session");
  }
  // The bus's commands for unknown sessions are dropped, never thrown.
  const double u[8] = {};
  manager.busControlCommand("nope", 0, u, 8);
  manager.shutdown();
}

TEST(SessionManager, ABadBodyIsRefusedAndCreatesNothing) {
  SessionManager manager(smallConfig(), nullptr);
  const Error mode = errorOf([&] { manager.create({{"scenario", {{"preset", "paper"}}}, {"mode", "warp"}}); });
  EXPECT_EQ(mode.kind(), ErrorKind::kInvalidInput);
  EXPECT_EQ(mode.path(), "mode");
  const Error scenario = errorOf([&] { manager.create({{"scenario", {{"dt", -1}}}}); });
  EXPECT_EQ(scenario.kind(), ErrorKind::kInvalidInput);
  EXPECT_EQ(scenario.path().rfind("scenario", 0), 0u) << scenario.path();
  EXPECT_TRUE(manager.live().empty());
  manager.shutdown();
}

TEST(SessionManager, AtTheLimitTheOldestEndedSessionMakesRoomAndNoneEndedIsRefused) {
  SessionManager manager(smallConfig(2), nullptr);
  auto first = manager.create(longRun());
  auto second = manager.create(longRun());
  const Error full = errorOf([&] { manager.create(longRun()); });
  EXPECT_EQ(full.kind(), ErrorKind::kLimitReached);
  EXPECT_EQ(full.code(), "too_many_sessions");
  EXPECT_EQ(manager.live().size(), 2u);

  second->stop();  // ended: the one evicted, though it is not the oldest
  auto third = manager.create(longRun());
  EXPECT_EQ(errorOf([&] { manager.get(second->id()); }).code(), "unknown_session");
  EXPECT_EQ(idsOf(manager.list()), (std::vector<std::string>{first->id(), third->id()}));
  manager.shutdown();
}

TEST(SessionManager, SessionsAreListedOldestFirstWithDistinctIds) {
  SessionManager manager(smallConfig(), nullptr);
  std::vector<std::string> ids;
  for (int i = 0; i < 4; ++i) ids.push_back(manager.create(longRun())->id());
  EXPECT_EQ(idsOf(manager.list()), ids);
  std::vector<std::string> live;
  for (const auto& s : manager.live()) live.push_back(s->id());
  EXPECT_EQ(live, ids);
  for (std::size_t i = 1; i < ids.size(); ++i) EXPECT_NE(ids[i], ids[i - 1]);
  manager.shutdown();
}

TEST(SessionManager, RemoveStopsAndForgetsASession) {
  SessionManager manager(smallConfig(), nullptr);
  auto session = manager.create(longRun());
  const std::string id = session->id();
  manager.remove(id);
  EXPECT_EQ(session->state(), SessionState::kStopped);
  EXPECT_EQ(errorOf([&] { manager.get(id); }).kind(), ErrorKind::kNotFound);
  EXPECT_EQ(errorOf([&] { manager.remove(id); }).kind(), ErrorKind::kNotFound);
  EXPECT_TRUE(manager.live().empty());
  manager.shutdown();
}

TEST(SessionManager, AReplayOfARunWithACommandReproducesItsSamplesBitForBit) {
  SessionManager manager(smallConfig(), nullptr);
  // Real time, so the command lands at a step the wall clock picks; the replay, fast, must
  // apply it at the logged step.
  auto original = manager.create({{"scenario", {{"preset", "paper"}, {"duration", 3600}}}, {"mode", "realtime"}});
  ASSERT_TRUE(waitUntil([&] { return original->simTime() > 0.01; }));
  original->patchDisturbance(json::array());  // the disturbance off from the next step
  ASSERT_TRUE(waitUntil([&] { return original->simTime() > 0.03; }));
  original->stop();
  const json log = manager.commandLog(original->id())["commands"];
  ASSERT_EQ(log.size(), 2u);  // the disturbance change and the stop

  auto replay = manager.replay(original->id(), {{"mode", "fast"}});
  ASSERT_TRUE(waitUntil([&] { return isTerminal(replay->state()); }));
  EXPECT_EQ(replay->state(), SessionState::kStopped);
  const io::SampleSet a = manager.samples(original->id(), SampleQuery{});
  const io::SampleSet b = manager.samples(replay->id(), SampleQuery{});
  ASSERT_GT(a.samples.size(), 10u);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t i = 0; i < a.samples.size(); ++i)
    ASSERT_TRUE(sameSample(a.samples[i], b.samples[i])) << "sample " << i << " (step " << a.samples[i].step << ")";
  EXPECT_EQ(manager.describe(replay->id())["metrics"], manager.describe(original->id())["metrics"]);
  manager.shutdown();
}

}  // namespace
}  // namespace amsim::engine
