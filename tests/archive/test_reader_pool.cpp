// The readers' connection pool alone, then through SqliteArchive: a reader per
// connection, more connections only when all are lent, a bound past which readers wait,
// and readers that read side by side (one in the middle of a long read does not hold up
// another) while the writer commits.
#include "server/archive/reader_pool.hpp"

#include "server/archive/database.hpp"
#include "server/archive/run_store.hpp"
#include "server/archive/sqlite_archive.hpp"
#include "tests/support/temp_dir.hpp"

#include <SQLiteCpp/Database.h>
#include <SQLiteCpp/Statement.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

namespace amsim::archive {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;

struct TempDir : test::TempDir {
  TempDir() : test::TempDir("amsim-reader-pool-test") {}
};

json describeAtStart(const std::string& id) {
  return {{"id", id}, {"state", "running"}, {"controller", "smc"}, {"scenario_name", "test"},
          {"created_at", 1.0e9}, {"t", 0.0}, {"steps", 0}, {"archive", {{"every_steps", 1}}},
          {"scenario", {{"preset", "paper"}}}, {"mode", "fast"}};
}

std::filesystem::path createdDatabase(const TempDir& dir) {
  const auto file = databaseFile(dir.path());
  openForWriting(file);  // creates and migrates, then closes
  return file;
}

// Waits for `condition` up to `limit`; true when it held.
template <class F>
bool eventually(F condition, std::chrono::milliseconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < deadline) {
    if (condition()) return true;
    std::this_thread::sleep_for(1ms);
  }
  return condition();
}

TEST(ReaderPool, ReusesAnIdleConnectionAndOpensAnotherOnlyWhenAllAreLent) {
  TempDir dir;
  const ReaderPool pool(createdDatabase(dir), true, 3);
  EXPECT_EQ(pool.opened(), 1u);  // the first at construction
  const RunStore* first = nullptr;
  {
    auto lease = pool.acquire();
    first = &lease.runs();
    EXPECT_EQ(pool.lent(), 1u);
  }
  EXPECT_EQ(pool.lent(), 0u);
  auto a = pool.acquire();
  EXPECT_EQ(&a.runs(), first);  // the idle one again
  EXPECT_EQ(pool.opened(), 1u);
  auto b = pool.acquire();
  EXPECT_NE(&b.runs(), &a.runs());
  EXPECT_NE(&b.runs().database(), &a.runs().database());
  EXPECT_EQ(pool.opened(), 2u);
  EXPECT_EQ(pool.lent(), 2u);
}

TEST(ReaderPool, AReaderPastTheBoundWaitsUntilAConnectionComesBack) {
  TempDir dir;
  const ReaderPool pool(createdDatabase(dir), true, 2);
  auto a = pool.acquire();
  std::optional<ReaderPool::Lease> b(pool.acquire());
  std::atomic<bool> got{false};
  std::thread third([&] {
    auto c = pool.acquire();
    got = true;
  });
  // Both connections are lent: the third reader must not get one (nor open a third).
  EXPECT_FALSE(eventually([&] { return got.load(); }, 200ms));
  EXPECT_EQ(pool.opened(), 2u);
  b.reset();
  EXPECT_TRUE(eventually([&] { return got.load(); }, 10000ms));
  third.join();
  EXPECT_EQ(pool.opened(), 2u);
  EXPECT_EQ(pool.lent(), 1u);
}

TEST(ReaderPool, AReaderInTheMiddleOfAReadDoesNotHoldUpAnotherWhileTheWriterCommits) {
  TempDir dir;
  const auto file = createdDatabase(dir);
  RunStore writer(openForWriting(file));
  writer.insertRun("r-1", describeAtStart("r-1"));
  const ReaderPool pool(file, true, 2);

  auto slow = pool.acquire();
  // A read left half-done: its statement holds a read transaction on its snapshot.
  SQLite::Statement scan(slow.runs().database(), "SELECT id FROM runs");
  ASSERT_TRUE(scan.executeStep());

  writer.insertRun("r-2", describeAtStart("r-2"));
  {
    auto other = pool.acquire();  // would wait forever behind `slow` on one connection
    EXPECT_TRUE(other.runs().hasRun("r-1"));
    EXPECT_TRUE(other.runs().hasRun("r-2"));  // a new read sees the writer's commit
  }
  EXPECT_FALSE(scan.executeStep());  // the half-done read still sees its own snapshot: r-1 only
}

TEST(ReaderPool, ARefusedFileIsRefusedAtConstruction) {
  TempDir dir;
  EXPECT_THROW(ReaderPool(dir.path() / "missing.db", true, 2), std::exception);
}

TEST(ReaderPool, ManyThreadsReadThroughTheArchiveWhileItRecords) {
  TempDir dir;
  ArchiveOptions options{dir.path(), OpenMode::kServer};
  options.max_reader_connections = 3;
  SqliteArchive archive(options);
  constexpr int kRuns = 40;
  std::atomic<bool> writing{true};
  std::thread recorder([&] {
    for (int i = 0; i < kRuns; ++i) {
      const std::string id = "r-" + std::to_string(i);
      archive.runStarted(id, describeAtStart(id));
      json end = describeAtStart(id);
      end["state"] = "finished";
      archive.stateChanged(id, {"finished", "", 0.0, 0, 0.0});
      archive.runEnded(id, end);
    }
    archive.flush();
    writing = false;
  });
  std::atomic<int> failures{0};
  std::vector<std::thread> readers;
  for (int r = 0; r < 6; ++r)
    readers.emplace_back([&] {
      while (writing) {
        for (const auto& brief : archive.briefs())
          if (!archive.describe(brief["id"].get<std::string>())) ++failures;  // listed, so it reads back
        (void)archive.stats();
      }
    });
  recorder.join();
  for (auto& t : readers) t.join();
  EXPECT_EQ(failures.load(), 0);
  EXPECT_EQ(archive.briefs().size(), static_cast<std::size_t>(kRuns));
  for (int i = 0; i < kRuns; ++i) EXPECT_EQ(archive.describe("r-" + std::to_string(i)).value()["state"], "finished");
}

}  // namespace
}  // namespace amsim::archive
