// engine/archive_backfill against a real SqliteArchive, without a server: a run recorded
// with a gap is re-simulated and filled bit for bit; a gap whose stored neighbour does not
// replay, or a gap at the end of an interrupted run, is refused with the reason.
#include "server/archive/sqlite_archive.hpp"
#include "server/engine/archive_backfill.hpp"
#include "server/io/result_json.hpp"
#include "server/io/scenario_json.hpp"
#include "sim/metrics.hpp"
#include "sim/simulation.hpp"

#include "tests/support/temp_dir.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>

namespace amsim::engine {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A directory of this file's tests (tests/support/temp_dir.hpp).
struct TempDir : test::TempDir {
  TempDir() : test::TempDir("amsim-backfill-test") {}
};

bool bitEqual(const sim::Sample& a, const sim::Sample& b) {
  auto same = [](const double* x, const double* y, int n) { return std::memcmp(x, y, 8 * n) == 0; };
  return a.step == b.step && same(&a.t, &b.t, 1) && same(a.xi.data(), b.xi.data(), 8) &&
         same(a.xi_dot.data(), b.xi_dot.data(), 8) && same(a.u.data(), b.u.data(), 8) &&
         same(a.f_hat.data(), b.f_hat.data(), 8) && same(a.s.data(), b.s.data(), 8) &&
         same(a.c_hat.data(), b.c_hat.data(), 3);
}

constexpr std::uint64_t kEvery = 10;

// A 0.2 s paper run, every 10th step archived, as a session records it; the samples with
// first <= step <= last are left out and reported as a gap. Returns every archived sample.
std::vector<sim::Sample> recordRun(archive::SqliteArchive& archive, const std::string& id, std::uint64_t first,
                                   std::uint64_t last, bool ended, const sim::Sample* tamper = nullptr) {
  sim::Scenario scenario = io::presetScenario("paper");
  scenario.duration = 0.2;
  const json scenario_json = io::scenarioToJson(scenario);
  json describe = {{"id", id}, {"state", "running"}, {"scenario", scenario_json}, {"mode", "fast"},
                   {"created_at", 1.0e9}, {"t", 0.0}, {"steps", 0}, {"archive", {{"every_steps", kEvery}}}};
  archive.runStarted(id, describe);
  sim::Simulation sim(scenario);
  sim::MetricsAccumulator metrics(scenario.metrics, scenario.actuators.limits);
  std::vector<sim::Sample> all, chunk;
  SampleGap gap{first, last, 0, ""};
  auto keep = [&](const sim::Sample& s) {
    metrics.add(s);
    if (s.step % kEvery != 0) return;
    all.push_back(s);
    if (s.step >= first && s.step <= last) {
      ++gap.samples;
      if (s.step == last || s.step + kEvery > last) {
        ASSERT_TRUE(archive.appendSamples(id, std::move(chunk)));
        chunk.clear();
        archive.sampleGap(id, gap);
      }
      return;
    }
    chunk.push_back(tamper && tamper->step == s.step ? *tamper : s);
  };
  keep(sim.sample());
  while (sim.steps() < scenario.totalSteps() && sim.advance()) keep(sim.sample());
  if (!chunk.empty()) {
    EXPECT_TRUE(archive.appendSamples(id, std::move(chunk)));
  }
  if (ended) {
    describe["state"] = "finished";
    describe["t"] = sim.time();
    describe["steps"] = sim.steps();
    describe["metrics"] = io::metricsToJson(metrics.summary());
    archive.runEnded(id, describe);
  }
  archive.flush();
  return all;
}

TEST(Backfill, FillsAGapBitForBitAndTheRunReadsComplete) {
  TempDir dir;
  archive::SqliteArchive archive({dir.path(), archive::OpenMode::kServer});
  const auto all = recordRun(archive, "b-1", 500, 990, true);
  EXPECT_EQ(archive.status("b-1")["state"], "incomplete");
  EXPECT_EQ(archive.runsToBackfill(), std::vector<std::string>{"b-1"});
  std::atomic<bool> cancelled{false};
  const BackfillResult result = backfillRun(archive, "b-1", ServerDefaults{}, cancelled);
  EXPECT_EQ(result.gaps_filled, 1u);
  EXPECT_EQ(result.samples_filled, 50u);
  EXPECT_EQ(result.gaps_refused, 0u);
  const json status = archive.status("b-1");
  EXPECT_EQ(status["state"], "complete") << status;
  EXPECT_EQ(status["backfilled"], 50);
  const auto stored = archive.loadSamples("b-1", -INFINITY, INFINITY);
  ASSERT_TRUE(stored.has_value());
  ASSERT_EQ(stored->size(), all.size());
  for (std::size_t i = 0; i < all.size(); ++i) ASSERT_TRUE(bitEqual((*stored)[i], all[i])) << i;
}

TEST(Backfill, AGapAtTheEndIsCheckedAgainstTheFinalStepTimeAndMetrics) {
  TempDir dir;
  archive::SqliteArchive archive({dir.path(), archive::OpenMode::kServer});
  const auto all = recordRun(archive, "b-2", 1500, 2000, true);
  std::atomic<bool> cancelled{false};
  EXPECT_EQ(backfillRun(archive, "b-2", ServerDefaults{}, cancelled).gaps_filled, 1u);
  EXPECT_EQ(archive.status("b-2")["state"], "complete");
  EXPECT_EQ(archive.loadSamples("b-2", -INFINITY, INFINITY)->size(), all.size());
}

TEST(Backfill, RefusesAGapWhoseStoredNeighbourDoesNotReplay) {
  TempDir dir;
  archive::SqliteArchive archive({dir.path(), archive::OpenMode::kServer});
  sim::Sample wrong;  // the neighbour at step 490, one ulp off in u[0]
  {
    TempDir scratch;
    archive::SqliteArchive other({scratch.path(), archive::OpenMode::kServer});
    wrong = recordRun(other, "x", 0, 0, true)[49];
  }
  ASSERT_EQ(wrong.step, 490u);
  wrong.u[0] = std::nextafter(wrong.u[0], INFINITY);
  recordRun(archive, "b-3", 500, 990, true, &wrong);
  std::atomic<bool> cancelled{false};
  const BackfillResult result = backfillRun(archive, "b-3", ServerDefaults{}, cancelled);
  EXPECT_EQ(result.gaps_filled, 0u);
  EXPECT_EQ(result.gaps_refused, 1u);
  archive.flush();
  const json status = archive.status("b-3");
  EXPECT_EQ(status["state"], "incomplete") << status;
  EXPECT_NE(status["gaps"][0]["error"].get<std::string>().find("sample at step 490 differs"), std::string::npos)
      << status;
  EXPECT_TRUE(archive.runsToBackfill().empty());
}

TEST(Backfill, RefusesAGapAtTheEndOfAnInterruptedRun) {
  TempDir dir;
  {
    archive::SqliteArchive archive({dir.path(), archive::OpenMode::kServer});
    recordRun(archive, "b-4", 1500, 2000, false);  // the process dies before the run ends
  }
  archive::SqliteArchive archive({dir.path(), archive::OpenMode::kServer});
  std::atomic<bool> cancelled{false};
  EXPECT_EQ(backfillRun(archive, "b-4", ServerDefaults{}, cancelled).gaps_refused, 1u);
  archive.flush();
  const json status = archive.status("b-4");
  EXPECT_EQ(status["state"], "incomplete") << status;
  EXPECT_NE(status["gaps"][0]["error"].get<std::string>().find("interrupted"), std::string::npos) << status;
}

}  // namespace
}  // namespace amsim::engine
