// engine::SimulationPool: the workers advance what is scheduled to its end, a resumed
// session hands itself back, background tasks run slice after slice until they say they are
// done (and then are forgotten), and a lockstep session queued at its (hour-long) timeout
// runs as soon as its command arrives (wake). No timing assertions: every wait has a
// deadline and only a missing outcome fails.
#include "server/engine/simulation_pool.hpp"

#include "engine_wait.hpp"
#include "server/engine/client_channel.hpp"
#include "server/engine/run_options.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace amsim::engine {
namespace {

using nlohmann::json;

PoolSettings twoWorkers() {
  PoolSettings settings;
  settings.workers = 2;
  return settings;
}

std::shared_ptr<Session> makeSession(const std::string& id, const json& body, SessionScheduler* scheduler) {
  return std::make_shared<Session>(id, parseSessionSpec(body, ServerDefaults{}), SessionLimits{}, nullptr, nullptr,
                                   scheduler);
}

json fastRun(double duration) {
  return {{"scenario", {{"preset", "paper"}, {"duration", duration}}}, {"mode", "fast"}};
}

TEST(SimulationPool, AdvancesAScheduledFastSessionToItsEndAndCountsItsSteps) {
  SimulationPool pool(twoWorkers());
  EXPECT_EQ(pool.workers(), 2);
  auto session = makeSession("a", fastRun(0.02), &pool);
  pool.schedule(session);
  ASSERT_TRUE(waitUntil([&] { return session->state() == SessionState::kFinished; }));
  const std::uint64_t steps = session->scenario().totalSteps();
  EXPECT_EQ(session->describe()["steps"].get<std::uint64_t>(), steps);
  // Counted when the batch returns, just after the session ended in it.
  EXPECT_TRUE(waitUntil([&] { return pool.stepsTotal() == steps; })) << pool.stepsTotal() << " of " << steps;
}

TEST(SimulationPool, FastSessionsShareTheWorkersAndAllFinish) {
  SimulationPool pool(twoWorkers());
  std::vector<std::shared_ptr<Session>> sessions;
  for (int i = 0; i < 6; ++i) {
    sessions.push_back(makeSession("s" + std::to_string(i), fastRun(0.01 * (i + 1)), &pool));
    pool.schedule(sessions.back());
    pool.schedule(sessions.back());  // scheduling twice runs it once
  }
  std::uint64_t steps = 0;
  for (const auto& s : sessions) {
    ASSERT_TRUE(waitUntil([&] { return s->state() == SessionState::kFinished; })) << s->id();
    steps += s->scenario().totalSteps();
  }
  EXPECT_TRUE(waitUntil([&] { return pool.stepsTotal() == steps; })) << pool.stepsTotal() << " of " << steps;
}

TEST(SimulationPool, APausedSessionIsNotRunUntilItsResumeHandsItBack) {
  SimulationPool pool(twoWorkers());
  auto session = makeSession("p", fastRun(0.02), &pool);
  session->pause();
  pool.schedule(session);  // not runnable: nothing to do
  EXPECT_EQ(session->state(), SessionState::kPaused);
  session->resume();  // schedules itself
  ASSERT_TRUE(waitUntil([&] { return session->state() == SessionState::kFinished; }));
  EXPECT_EQ(session->describe()["steps"].get<std::uint64_t>(), session->scenario().totalSteps());
}

class CountingTask : public BackgroundTask {
 public:
  explicit CountingTask(int slices) : slices_(slices) {}
  bool runSlice(std::chrono::steady_clock::duration) override { return ++ran_ < slices_; }
  int ran() const { return ran_.load(); }

 private:
  const int slices_;
  std::atomic<int> ran_{0};
};

TEST(SimulationPool, BackgroundTasksRunUntilTheySayTheyAreDoneAndAreThenForgotten) {
  SimulationPool pool(twoWorkers());
  auto first = std::make_shared<CountingTask>(5);
  pool.submit(first);
  ASSERT_TRUE(waitUntil([&] { return first->ran() == 5; }));
  // A second task's slices go round the same queue: the first, done, gets none of them.
  auto second = std::make_shared<CountingTask>(20);
  pool.submit(second);
  ASSERT_TRUE(waitUntil([&] { return second->ran() == 20; }));
  EXPECT_EQ(first->ran(), 5);
}

TEST(SimulationPool, BackgroundTasksAndFastSessionsBothProgress) {
  SimulationPool pool(twoWorkers());
  auto task = std::make_shared<CountingTask>(50);
  pool.submit(task);
  auto session = makeSession("f", fastRun(0.05), &pool);
  pool.schedule(session);
  ASSERT_TRUE(waitUntil([&] { return session->state() == SessionState::kFinished; }));
  ASSERT_TRUE(waitUntil([&] { return task->ran() == 50; }));
}

// The seq of the next control request in the channel (other frames skipped), once one
// comes; nullopt once the session has ended instead.
std::optional<std::uint64_t> nextRequest(ClientChannel& channel, const Session& session) {
  std::optional<std::uint64_t> seq;
  waitUntil([&] {
    while (auto frame = channel.pop()) {
      const json message = json::parse(*frame->frame);
      if (message.value("type", "") == "control_request") {
        seq = message["seq"].get<std::uint64_t>();
        return true;
      }
    }
    return isTerminal(session.state());
  });
  return seq;
}

TEST(SimulationPool, ALockstepSessionWaitingOnItsTimeoutRunsAsSoonAsItsCommandArrives) {
  SimulationPool pool(twoWorkers());
  const json body = {{"scenario",
                      {{"preset", "paper"},
                       {"duration", 0.003},
                       {"controller",
                        {{"type", "external"},
                         {"external", {{"transport", "websocket"}, {"sync", "lockstep"}, {"timeout", 3600}}}}}}},
                     {"mode", "fast"}};
  auto session = makeSession("x", body, &pool);
  TelemetryCounters counters;
  auto controller = std::make_shared<ClientChannel>(64, counters, nullptr);
  session->attachController(controller);
  pool.schedule(session);
  const double zeros[8] = {};
  std::uint64_t answered = 0;
  std::uint64_t expected_seq = 0;
  // Every instant waits for its command; without the wake each would wait an hour.
  while (const auto seq = nextRequest(*controller, *session)) {
    EXPECT_EQ(*seq, expected_seq);  // one instant per step (sample_period 0), in order
    EXPECT_TRUE(session->acceptControl(*seq, zeros, 8).accepted);
    ++answered;
    ++expected_seq;
  }
  EXPECT_EQ(session->state(), SessionState::kFinished);
  EXPECT_GE(answered, session->scenario().totalSteps());
  const json link = session->controllerLink();
  EXPECT_EQ(link["requests"].get<std::uint64_t>(), answered);
  EXPECT_EQ(link["commands"].get<std::uint64_t>(), answered);
  EXPECT_EQ(link["timeouts"].get<std::uint64_t>(), 0u);
}

TEST(SimulationPool, StopJoinsTheWorkersWithWorkStillQueued) {
  SimulationPool pool(twoWorkers());
  auto session = makeSession("long", fastRun(1000.0), &pool);
  pool.schedule(session);
  ASSERT_TRUE(waitUntil([&] { return pool.stepsTotal() > 0; }));
  pool.stop();
  const std::uint64_t steps = pool.stepsTotal();
  EXPECT_LT(steps, session->scenario().totalSteps());
  EXPECT_EQ(session->state(), SessionState::kRunning);  // stopping the pool does not end sessions
}

}  // namespace
}  // namespace amsim::engine
