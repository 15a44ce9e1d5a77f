// The SQLite run archive alone (no server): storage format, schema migrations, recording
// and reading, interrupted runs, the bounded queue, write failures and retention.
#include "server/archive/sample_codec.hpp"
#include "server/archive/schema.hpp"
#include "server/archive/sqlite_archive.hpp"

#include <SQLiteCpp/Database.h>
#include "tests/support/temp_dir.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <thread>

namespace amsim::archive {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A directory of this file's tests (tests/support/temp_dir.hpp).
struct TempDir : test::TempDir {
  TempDir() : test::TempDir("amsim-archive-test") {}
};

sim::Sample randomSample(std::mt19937_64& rng, std::uint64_t step) {
  std::uniform_real_distribution<double> u(-1e3, 1e3);
  sim::Sample s;
  s.step = step;
  s.t = static_cast<double>(step) * 1e-4;
  for (VecN* v : {&s.xi, &s.xi_dot, &s.xi_ref, &s.e, &s.u, &s.f_hat, &s.f, &s.s})
    for (int i = 0; i < 8; ++i) (*v)[i] = u(rng);
  s.c_hat = Vec3(u(rng), -0.0, std::numeric_limits<double>::denorm_min());
  s.xi[0] = std::numeric_limits<double>::quiet_NaN();  // a diverging run still stores what it had
  return s;
}

bool bitEqual(const sim::Sample& a, const sim::Sample& b) {
  // Field by field: the struct may have padding whose bytes are unspecified.
  auto same = [](const double* x, const double* y, int n) { return std::memcmp(x, y, 8 * n) == 0; };
  return a.step == b.step && same(&a.t, &b.t, 1) && same(a.xi.data(), b.xi.data(), 8) &&
         same(a.xi_dot.data(), b.xi_dot.data(), 8) && same(a.xi_ref.data(), b.xi_ref.data(), 8) &&
         same(a.e.data(), b.e.data(), 8) && same(a.u.data(), b.u.data(), 8) &&
         same(a.f_hat.data(), b.f_hat.data(), 8) && same(a.f.data(), b.f.data(), 8) &&
         same(a.s.data(), b.s.data(), 8) && same(a.c_hat.data(), b.c_hat.data(), 3);
}

json describeAtStart(const std::string& id) {
  return {{"id", id}, {"state", "running"}, {"controller", "anftsmc"}, {"scenario_name", "test"},
          {"created_at", 1.0e9}, {"t", 0.0}, {"steps", 0}, {"archive", {{"every_steps", 1}}},
          {"scenario", {{"preset", "paper"}}}, {"mode", "fast"}};
}

std::vector<sim::Sample> chunk(std::mt19937_64& rng, std::uint64_t first, std::size_t n) {
  std::vector<sim::Sample> out;
  for (std::size_t i = 0; i < n; ++i) out.push_back(randomSample(rng, first + i));
  return out;
}

TEST(SampleCodec, RoundTripIsBitIdentical) {
  std::mt19937_64 rng(7);
  const auto samples = chunk(rng, 1, 100);
  std::string blob;
  encodeSamples(samples, blob);
  EXPECT_EQ(blob.size(), samples.size() * kBytesPerSample);
  std::vector<sim::Sample> back;
  decodeSamples(blob.data(), blob.size(), kDof, back);
  ASSERT_EQ(back.size(), samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) EXPECT_TRUE(bitEqual(samples[i], back[i])) << i;
}

TEST(SampleCodec, RejectsATruncatedChunk) {
  std::vector<sim::Sample> out;
  std::string blob(kBytesPerSample + 3, '\0');
  EXPECT_THROW(decodeSamples(blob.data(), blob.size(), kDof, out), std::runtime_error);
}

TEST(Schema, MigratesAnOlderArchiveInPlaceAndKeepsItsRuns) {
  TempDir dir;
  const auto path = SqliteArchive::databasePath(dir.path()).string();
  {
    SQLite::Database db(path, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    migrate(db, 1);
    EXPECT_EQ(schemaVersion(db), 1);
    db.exec("INSERT INTO runs (id, created_at, state, describe) VALUES ('old-1', 1, 'finished', '{\"id\":\"old-1\"}')");
  }
  SqliteArchive archive({dir.path(), OpenMode::kServer});
  {
    SQLite::Database db(path, SQLite::OPEN_READONLY);
    EXPECT_EQ(schemaVersion(db), kSchemaVersion);
  }
  const auto run = archive.describe("old-1");
  ASSERT_TRUE(run.has_value());
  EXPECT_EQ((*run)["state"], "finished");
  EXPECT_EQ((*run)["archived"], true);
  // Listed although it has no stored brief (added in version 3), in creation order with
  // a run recorded by this version.
  archive.runStarted("new-1", describeAtStart("new-1"));
  archive.flush();
  const auto briefs = archive.briefs();
  ASSERT_EQ(briefs.size(), 2u);
  EXPECT_EQ(briefs[0]["id"], "old-1");
  EXPECT_EQ(briefs[1]["id"], "new-1");
  EXPECT_EQ(briefs[1]["state"], "running");
  EXPECT_FALSE(briefs[1].contains("scenario"));
}

TEST(Schema, RefusesAnArchiveOfANewerVersion) {
  TempDir dir;
  {
    SQLite::Database db(SqliteArchive::databasePath(dir.path()).string(), SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    db.exec("PRAGMA user_version = " + std::to_string(kSchemaVersion + 5));
  }
  try {
    SqliteArchive archive({dir.path(), OpenMode::kServer});
    FAIL() << "opened an archive of a newer schema";
  } catch (const ArchiveError& e) {
    EXPECT_NE(std::string(e.what()).find("newer than this amsim"), std::string::npos) << e.what();
  }
}

TEST(Archive, RecordsARunAndReadsItBackBitForBit) {
  TempDir dir;
  std::mt19937_64 rng(1);
  std::vector<sim::Sample> all;
  {
    SqliteArchive archive({dir.path(), OpenMode::kServer});
    archive.runStarted("r-1", describeAtStart("r-1"));
    archive.commandChanged("r-1", {{"seq", 1}, {"kind", "gains"}, {"status", "queued"}, {"step", 5}});
    archive.commandChanged("r-1", {{"seq", 1}, {"kind", "gains"}, {"status", "applied"}, {"step", 5}});
    for (int c = 0; c < 4; ++c) {
      auto part = chunk(rng, 1 + 50 * c, 50);
      all.insert(all.end(), part.begin(), part.end());
      ASSERT_TRUE(archive.appendSamples("r-1", std::move(part)));
    }
    archive.stateChanged("r-1", {"finished", "", all.back().t, 200, 2.0});
    json final_describe = describeAtStart("r-1");
    final_describe["state"] = "finished";
    final_describe["steps"] = 200;
    archive.runEnded("r-1", final_describe);
    archive.flush();
    EXPECT_EQ(archive.status("r-1")["samples_stored"], 200);
    EXPECT_EQ(archive.status("r-1")["state"], "complete");
  }
  SqliteArchive reader({dir.path(), OpenMode::kReadOnly});
  EXPECT_FALSE(reader.serverRunning());
  const auto run = reader.describe("r-1");
  ASSERT_TRUE(run.has_value());
  EXPECT_EQ((*run)["state"], "finished");
  EXPECT_EQ((*run)["steps"], 200);
  EXPECT_EQ((*run)["archive"]["state"], "complete");
  const auto commands = reader.commands("r-1");
  ASSERT_TRUE(commands.has_value());
  ASSERT_EQ(commands->size(), 1u);  // the status change replaced the queued entry
  EXPECT_EQ((*commands)[0]["status"], "applied");
  const auto back = reader.loadSamples("r-1", -INFINITY, INFINITY);
  ASSERT_TRUE(back.has_value());
  ASSERT_EQ(back->size(), all.size());
  for (std::size_t i = 0; i < all.size(); ++i) EXPECT_TRUE(bitEqual(all[i], (*back)[i])) << i;
  // A time window reads only what it covers.
  const auto window = reader.loadSamples("r-1", all[60].t, all[70].t);
  ASSERT_TRUE(window.has_value());
  EXPECT_GE(window->size(), 11u);
  EXPECT_FALSE(reader.describe("nope").has_value());
}

TEST(Archive, ARunOfADeadProcessIsInterruptedAtItsLastStoredSample) {
  TempDir dir;
  std::mt19937_64 rng(2);
  double last_t = 0.0;
  {
    SqliteArchive archive({dir.path(), OpenMode::kServer});
    archive.runStarted("live-1", describeAtStart("live-1"));
    auto part = chunk(rng, 1, 30);
    last_t = part.back().t;
    archive.appendSamples("live-1", std::move(part));
    archive.flush();
    // While the server holds the data dir, a reader sees the run as live.
    SqliteArchive reader({dir.path(), OpenMode::kReadOnly});
    EXPECT_TRUE(reader.serverRunning());
    EXPECT_EQ((*reader.describe("live-1"))["state"], "running");
    EXPECT_EQ(reader.briefs().at(0)["steps"], 30);  // the row's position, newer than the brief
    // The archive closes without the run ending, as when the process is killed.
  }
  {
    SqliteArchive reader({dir.path(), OpenMode::kReadOnly});
    EXPECT_EQ((*reader.describe("live-1"))["state"], "interrupted");  // no server: not live
    EXPECT_EQ(reader.briefs().at(0)["state"], "interrupted");
  }
  SqliteArchive next({dir.path(), OpenMode::kServer});
  EXPECT_EQ(next.interruptedAtOpen(), 1u);
  const auto run = next.describe("live-1");
  ASSERT_TRUE(run.has_value());
  EXPECT_EQ((*run)["state"], "interrupted");
  EXPECT_EQ((*run)["t"].get<double>(), last_t);
  EXPECT_EQ((*run)["steps"], 30);
  EXPECT_EQ((*run)["archive"]["state"], "interrupted");
  EXPECT_TRUE((*run)["metrics"].is_null());
}

TEST(Archive, TwoServersCannotShareADataDir) {
  TempDir dir;
  SqliteArchive first({dir.path(), OpenMode::kServer});
  try {
    SqliteArchive second({dir.path(), OpenMode::kServer});
    FAIL() << "a second server opened the same data dir";
  } catch (const ArchiveError& e) {
    EXPECT_NE(std::string(e.what()).find("in use by another amsim serve"), std::string::npos) << e.what();
  }
}

TEST(Archive, AFullQueueRefusesAChunkWhichTheCallerKeepsAndReportsAsAGap) {
  TempDir dir;
  std::mt19937_64 rng(3);
  ArchiveOptions options{dir.path(), OpenMode::kServer};
  options.max_queue_samples = 1024;
  options.batch_interval = std::chrono::hours(1);  // the writer waits for flush(); the queue fills
  SqliteArchive archive(options);
  archive.runStarted("q-1", describeAtStart("q-1"));
  const auto first = chunk(rng, 1, 1000);
  ASSERT_TRUE(archive.appendSamples("q-1", std::vector<sim::Sample>(first)));
  auto refused = chunk(rng, 1001, 100);
  const auto refused_copy = refused;
  EXPECT_FALSE(archive.appendSamples("q-1", std::move(refused)));
  // Refused, not taken: the chunk is still the caller's, whole.
  ASSERT_EQ(refused.size(), 100u);
  EXPECT_TRUE(bitEqual(refused[99], refused_copy[99]));
  archive.sampleGap("q-1", {1001, 1100, 100, ""});
  const auto tail = chunk(rng, 1101, 10);
  archive.flush();
  ASSERT_TRUE(archive.appendSamples("q-1", std::vector<sim::Sample>(tail)));
  json final_describe = describeAtStart("q-1");
  final_describe["state"] = "finished";
  final_describe["steps"] = 1110;
  archive.runEnded("q-1", final_describe);
  archive.flush();
  // Ended with a gap: incomplete, never complete, with the gap listed; from the row now.
  json status = archive.status("q-1");
  EXPECT_EQ(status["state"], "incomplete") << status;
  EXPECT_EQ(status["samples_stored"], 1010);
  EXPECT_EQ(status["samples_dropped"], 100);
  ASSERT_EQ(status["gaps"].size(), 1u);
  EXPECT_EQ(status["gaps"][0]["first_step"], 1001);
  EXPECT_EQ(status["gaps"][0]["last_step"], 1100);
  EXPECT_EQ(archive.stats()["samples_dropped"], 100);
  EXPECT_EQ(archive.runsToBackfill(), std::vector<std::string>{"q-1"});
  EXPECT_EQ((*archive.describe("q-1"))["archive"]["state"], "incomplete");
  // The neighbours a backfill checks its re-simulation against.
  const auto edges = archive.storedSamples("q-1", 1000, 1101);
  ASSERT_EQ(edges.size(), 2u);
  EXPECT_TRUE(bitEqual(edges[0], first.back()));
  EXPECT_TRUE(bitEqual(edges[1], tail.front()));
  // Filled: every sample there, in order, and complete with the count backfilled.
  archive.fillGap("q-1", {1001, 1100, 100, ""}, std::vector<sim::Sample>(refused_copy));
  archive.flush();
  status = archive.status("q-1");
  EXPECT_EQ(status["state"], "complete") << status;
  EXPECT_EQ(status["samples_stored"], 1110);
  EXPECT_EQ(status["backfilled"], 100);
  EXPECT_FALSE(status.contains("gaps"));
  EXPECT_TRUE(archive.runsToBackfill().empty());
  const auto all = archive.loadSamples("q-1", -INFINITY, INFINITY);
  ASSERT_TRUE(all.has_value());
  ASSERT_EQ(all->size(), 1110u);
  for (std::size_t i = 0; i < all->size(); ++i) ASSERT_EQ((*all)[i].step, i + 1);
  EXPECT_TRUE(bitEqual((*all)[1000], refused_copy[0]));
  // A second fill of the same gap writes nothing.
  archive.fillGap("q-1", {1001, 1100, 100, ""}, std::vector<sim::Sample>(refused_copy));
  archive.flush();
  EXPECT_EQ(archive.status("q-1")["samples_stored"], 1110);
}

TEST(Archive, ARefusedGapKeepsTheRunIncompleteAndSaysWhyAfterARestart) {
  TempDir dir;
  std::mt19937_64 rng(8);
  {
    SqliteArchive archive({dir.path(), OpenMode::kServer});
    archive.runStarted("g-1", describeAtStart("g-1"));
    archive.appendSamples("g-1", chunk(rng, 1, 10));
    archive.sampleGap("g-1", {11, 20, 10, ""});
    archive.appendSamples("g-1", chunk(rng, 21, 10));
    json final_describe = describeAtStart("g-1");
    final_describe["state"] = "finished";
    archive.runEnded("g-1", final_describe);
    archive.refuseGap("g-1", {11, 20, 10, ""}, "the re-simulated sample at step 10 differs");
    archive.flush();
  }
  SqliteArchive next({dir.path(), OpenMode::kServer});
  const json status = next.status("g-1");
  EXPECT_EQ(status["state"], "incomplete") << status;
  EXPECT_EQ(status["gaps"][0]["error"], "the re-simulated sample at step 10 differs");
  EXPECT_TRUE(next.runsToBackfill().empty());  // refused gaps are not tried again
}

TEST(Archive, TheWriterForgetsARunOnceItsEndIsWritten) {
  TempDir dir;
  std::mt19937_64 rng(9);
  ArchiveOptions options{dir.path(), OpenMode::kServer};
  options.batch_interval = std::chrono::milliseconds(10);
  SqliteArchive archive(options);
  for (int r = 0; r < 50; ++r) {
    const std::string id = "m-" + std::to_string(r);
    archive.runStarted(id, describeAtStart(id));
    archive.appendSamples(id, chunk(rng, 1, 5));
    json final_describe = describeAtStart(id);
    final_describe["state"] = "finished";
    final_describe["steps"] = 5;
    archive.runEnded(id, final_describe);
  }
  archive.runStarted("live", describeAtStart("live"));
  archive.flush();
  EXPECT_EQ(archive.stats()["runs_tracked"], 1);  // only the live one
  // What the API needs afterwards comes from the row.
  const json status = archive.status("m-7");
  EXPECT_EQ(status["state"], "complete") << status;
  EXPECT_EQ(status["samples_stored"], 5);
  EXPECT_EQ((*archive.describe("m-7"))["steps"], 5);
  EXPECT_EQ(archive.status("live")["state"], "recording");
  EXPECT_EQ(archive.status("never")["state"], "deleted");
}

TEST(Archive, ALockedDatabaseHoldsTheWritesBackWithoutBlockingTheRecordingCalls) {
  TempDir dir;
  std::mt19937_64 rng(10);
  ArchiveOptions options{dir.path(), OpenMode::kServer};
  options.batch_interval = std::chrono::milliseconds(10);
  options.max_queue_samples = 500;
  SqliteArchive archive(options);
  archive.runStarted("l-1", describeAtStart("l-1"));
  archive.flush();
  // Another process's connection takes the write lock and keeps it.
  SQLite::Database other(SqliteArchive::databasePath(dir.path()).string(), SQLite::OPEN_READWRITE);
  other.exec("BEGIN IMMEDIATE");
  // The writer meets the lock (it waits in SQLite's busy handler, then gives up and keeps
  // the batch); meanwhile every recording call returns, the bounded ones refused at the
  // bound, while not one sample has been written.
  int accepted = 0, refused = 0;
  for (int c = 0; c < 20; ++c) {
    if (archive.appendSamples("l-1", chunk(rng, 1 + 50 * c, 50))) ++accepted;
    else ++refused;
    archive.commandChanged("l-1", {{"seq", c + 1}, {"kind", "gains"}, {"status", "applied"}, {"step", 1}});
  }
  EXPECT_EQ(accepted, 10);
  EXPECT_EQ(refused, 10);
  for (int i = 0; i < 400 && !archive.stats().contains("blocked"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the busy timeout is 5 s
  const json stats = archive.stats();
  ASSERT_TRUE(stats.contains("blocked")) << stats;
  EXPECT_NE(stats["blocked"].get<std::string>().find("locked"), std::string::npos) << stats;
  EXPECT_EQ(stats["samples_written"], 0);
  other.exec("ROLLBACK");
  archive.flush();  // the kept batch is written once the lock is gone
  const json after = archive.stats();
  EXPECT_EQ(after["samples_written"], 500) << after;
  EXPECT_FALSE(after.contains("blocked"));
  EXPECT_EQ(archive.status("l-1")["state"], "recording");
  EXPECT_EQ(archive.commands("l-1")->size(), 20u);
}

TEST(Archive, AWrittenChunkComesBackEmptyForReuseAndItsSamplesStayStored) {
  TempDir dir;
  std::mt19937_64 rng(5);
  ArchiveOptions options{dir.path(), OpenMode::kServer};
  options.batch_interval = std::chrono::milliseconds(10);
  SqliteArchive archive(options);
  EXPECT_EQ(archive.spareChunk().capacity(), 0u);  // nothing written yet
  archive.runStarted("r-1", describeAtStart("r-1"));
  const auto first = chunk(rng, 1, 300);
  ASSERT_TRUE(archive.appendSamples("r-1", std::vector<sim::Sample>(first)));
  archive.flush();
  std::vector<sim::Sample> spare = archive.spareChunk();
  EXPECT_TRUE(spare.empty());
  EXPECT_GE(spare.capacity(), 300u);
  // Filling the reused buffer and handing it over again stores the new samples, and the
  // first chunk's samples are unchanged (the archive kept no view into the buffer).
  const auto second = chunk(rng, 301, 300);
  spare.assign(second.begin(), second.end());
  ASSERT_TRUE(archive.appendSamples("r-1", std::move(spare)));
  archive.flush();
  const auto stored = archive.loadSamples("r-1", 0.0, 1e9);
  ASSERT_TRUE(stored.has_value());
  ASSERT_EQ(stored->size(), 600u);
  for (std::size_t i = 0; i < 300; ++i) {
    EXPECT_TRUE(bitEqual((*stored)[i], first[i])) << i;
    EXPECT_TRUE(bitEqual((*stored)[300 + i], second[i])) << 300 + i;
  }
}

TEST(Archive, RetentionDeletesTheOldestEndedRunsFirst) {
  TempDir dir;
  std::mt19937_64 rng(4);
  ArchiveOptions options{dir.path(), OpenMode::kServer};
  options.max_bytes = 3 * 1024 * 1024;
  options.batch_interval = std::chrono::milliseconds(10);
  options.retention_interval = std::chrono::milliseconds(0);
  {
    SqliteArchive archive(options);
    // Six ended runs of ~0.9 MiB each, then one live run: only ended ones may go.
    for (int r = 0; r < 6; ++r) {
      const std::string id = "old-" + std::to_string(r);
      json d = describeAtStart(id);
      d["created_at"] = 1000.0 + r;
      archive.runStarted(id, d);
      archive.appendSamples(id, chunk(rng, 1, 1500));
      d["state"] = "finished";
      archive.stateChanged(id, {"finished", "", 0.15, 1500, 1.0});
      archive.runEnded(id, d);
      archive.flush();
    }
    json live = describeAtStart("live");
    live["created_at"] = 1.0;  // the oldest of all, but running
    archive.runStarted("live", live);
    archive.appendSamples("live", chunk(rng, 1, 100));
    archive.flush();
    EXPECT_GT(archive.stats()["retention_deleted"].get<int>(), 0);
    EXPECT_TRUE(archive.describe("live").has_value());
    EXPECT_FALSE(archive.describe("old-0").has_value());
    EXPECT_TRUE(archive.describe("old-5").has_value());
    EXPECT_LE(fs::file_size(SqliteArchive::databasePath(dir.path())), options.max_bytes + 2 * 1024 * 1024);
  }
}

TEST(Archive, DeletedRunsAreGoneAtOnceAndFromDisk) {
  TempDir dir;
  std::mt19937_64 rng(5);
  {
    SqliteArchive archive({dir.path(), OpenMode::kServer});
    archive.runStarted("d-1", describeAtStart("d-1"));
    archive.appendSamples("d-1", chunk(rng, 1, 10));
    archive.runEnded("d-1", describeAtStart("d-1"));
    archive.flush();
    EXPECT_TRUE(archive.remove("d-1"));
    EXPECT_FALSE(archive.describe("d-1").has_value());  // before the writer ran
    EXPECT_FALSE(archive.remove("d-1"));
  }
  SqliteArchive reader({dir.path(), OpenMode::kReadOnly});
  EXPECT_FALSE(reader.describe("d-1").has_value());
  SQLite::Database db(SqliteArchive::databasePath(dir.path()).string(), SQLite::OPEN_READONLY);
  EXPECT_EQ(db.execAndGet("SELECT COUNT(*) FROM sample_chunks").getInt(), 0);
}

TEST(Archive, StudiesAndTheirRowsOutliveTheServerAndDeleteWithTheirRows) {
  TempDir dir;
  const json spec = {{"samples", 3}, {"seed", 1}};
  {
    SqliteArchive archive({dir.path(), OpenMode::kServer});
    archive.studySaved({"st-1", "running", "", 10.0, 0.0, "0123456789abcdef", spec, 0});
    archive.studyRowsAdded("st-1", {{2, "2,anftsmc,x"}, {0, "0,anftsmc,y"}});
    archive.studySaved({"st-2", "running", "", 11.0, 0.0, "fedcba9876543210", spec, 0});
    archive.studySaved({"st-2", "cancelled", "by a client", 11.0, 12.5, "fedcba9876543210", spec, 0});
    archive.flush();
    const auto listed = archive.studies();
    ASSERT_EQ(listed.size(), 2u);
    EXPECT_EQ(listed[0].id, "st-1");
    EXPECT_EQ(listed[0].rows, 2u);
  }
  {
    SqliteArchive archive({dir.path(), OpenMode::kServer});
    const auto one = archive.study("st-1");
    ASSERT_TRUE(one);
    EXPECT_EQ(one->state, "running");
    EXPECT_EQ(one->spec, spec);
    EXPECT_EQ(one->spec_hash, "0123456789abcdef");
    EXPECT_EQ(one->finished, 0.0);
    const auto rows = archive.studyRows("st-1");
    ASSERT_EQ(rows.size(), 2u);
    EXPECT_EQ(rows[0].index, 0u);
    EXPECT_EQ(rows[1].text, "2,anftsmc,x");
    const auto two = archive.study("st-2");
    ASSERT_TRUE(two);
    EXPECT_EQ(two->state, "cancelled");
    EXPECT_EQ(two->reason, "by a client");
    EXPECT_EQ(two->finished, 12.5);
    archive.studyRemoved("st-1");
    EXPECT_FALSE(archive.study("st-1"));  // at once, before the write
    archive.flush();
    EXPECT_TRUE(archive.studyRows("st-1").empty());
    EXPECT_EQ(archive.studies().size(), 1u);
  }
  SQLite::Database db((dir.path() / "runs.db").string());
  EXPECT_EQ(db.execAndGet("SELECT COUNT(*) FROM study_rows").getInt(), 0);
}

TEST(Archive, ADataDirThatIsAFileIsAClearError) {
  TempDir dir;
  const auto file = dir.path() / "not-a-dir";
  { std::ofstream(file) << "x"; }
  try {
    SqliteArchive archive({file, OpenMode::kServer});
    FAIL() << "opened a file as data dir";
  } catch (const ArchiveError& e) {
    EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace amsim::archive
