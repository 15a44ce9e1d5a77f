// The archive's half of GET /api/sessions (SqliteArchive::listBriefs) over 10,000 synthetic
// runs: filtered pages walked by cursor give exactly what filtering every run here gives,
// in order, with the matching total; excluded ids are neither listed nor counted; the page
// query reads through the created_at index instead of sorting the table.
#include "server/archive/listing_sql.hpp"
#include "server/archive/schema.hpp"
#include "server/archive/sqlite_archive.hpp"

#include <SQLiteCpp/Database.h>
#include "tests/support/temp_dir.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

namespace amsim::archive {
namespace {

namespace fs = std::filesystem;
using engine::ListPosition;
using engine::SessionListQuery;
using nlohmann::json;

// A directory of this file's tests (tests/support/temp_dir.hpp).
struct TempDir : test::TempDir {
  TempDir() : test::TempDir("amsim-listing-test") {}
};

constexpr int kRuns = 10000;
const char* const kControllers[] = {"smc", "anftsmc", "pid"};
const char* const kEndStates[] = {"finished", "stopped", "diverged", "finished", "failed"};

// Run i: pairs share a created_at (the id breaks the tie), the rest varies with i.
json runDescription(int i) {
  char id[16];
  std::snprintf(id, sizeof id, "run-%05d", i);
  return {{"id", id},
          {"state", kEndStates[i % 5]},
          {"controller", kControllers[i % 3]},
          {"scenario_name", (i % 2 ? "Alpha-" : "Beta-") + std::to_string(i % 10)},
          {"mode", "fast"},
          {"created_at", 1.7e9 + (i / 2)},
          {"t", 0.01},
          {"steps", 10},
          {"scenario", {{"preset", "paper"}}},
          {"archive", {{"every_steps", 1}}}};
}

class ArchiveListing : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    archive_ = new SqliteArchive({dir_->path(), OpenMode::kServer});
    for (int i = 0; i < kRuns; ++i) {
      json d = runDescription(i);
      all_.push_back(d);
      json start = d;
      start["state"] = "running";
      archive_->runStarted(d["id"], start);
      archive_->runEnded(d["id"], d);
    }
    archive_->flush();
  }
  static void TearDownTestSuite() {
    delete archive_;
    delete dir_;
    all_.clear();
  }

  // What a query must list: every run passing the filter and not excluded, in its order.
  static std::vector<std::string> expected(const SessionListQuery& q, const std::set<std::string>& excluded) {
    std::vector<json> picked;
    for (const auto& d : all_)
      if (!excluded.count(d["id"]) && engine::passesFilter(d, q.filter)) picked.push_back(d);
    std::sort(picked.begin(), picked.end(), [&](const json& a, const json& b) {
      return engine::listedBefore(engine::listPosition(a), engine::listPosition(b), q.newest_first);
    });
    std::vector<std::string> ids;
    for (const auto& d : picked) ids.push_back(d["id"]);
    return ids;
  }

  // Every page of `q` by cursor; checks each page's total.
  static std::vector<std::string> walk(SessionListQuery q, const std::set<std::string>& excluded,
                                       std::uint64_t expected_total) {
    std::vector<std::string> ids;
    for (int pages = 0; pages < kRuns; ++pages) {
      const engine::ArchivedBriefs page = archive_->listBriefs(q, excluded);
      EXPECT_EQ(page.total, expected_total);
      EXPECT_LE(page.briefs.size(), *q.limit);
      for (const auto& b : page.briefs) {
        EXPECT_EQ(b["archived"], true);
        ids.push_back(b["id"]);
      }
      if (page.briefs.size() < *q.limit) break;
      q.after = engine::listPosition(page.briefs.back());
    }
    return ids;
  }

  static TempDir* dir_;
  static SqliteArchive* archive_;
  static std::vector<json> all_;
};

TempDir* ArchiveListing::dir_ = nullptr;
SqliteArchive* ArchiveListing::archive_ = nullptr;
std::vector<json> ArchiveListing::all_;

TEST_F(ArchiveListing, AFilteredWalkByCursorListsEveryMatchingRunOnceInOrder) {
  SessionListQuery q;
  q.newest_first = true;
  q.limit = 50;
  q.filter.states = {"stopped", "failed"};
  q.filter.controller = "anftsmc";
  const std::set<std::string> excluded = {"run-09991", "run-00001", "not-a-run"};
  const auto want = expected(q, excluded);
  ASSERT_GT(want.size(), 200u);
  EXPECT_EQ(walk(q, excluded, want.size()), want);
}

TEST_F(ArchiveListing, TextSearchScenarioFilterAndOldestFirst) {
  SessionListQuery q;
  q.limit = 37;
  q.filter.text = "alpha-7";  // callers lower-case it; the stored name is Alpha-7
  auto want = expected(q, {});
  ASSERT_EQ(want.size(), static_cast<std::size_t>(kRuns / 10));
  EXPECT_EQ(walk(q, {}, want.size()), want);

  q.filter = {};
  q.filter.text = "run-0123";  // a substring of ids
  q.newest_first = true;
  want = expected(q, {});
  ASSERT_EQ(want.size(), 10u);
  EXPECT_EQ(walk(q, {}, 10), want);

  q.filter = {};
  q.filter.scenario = "Beta-4";
  want = expected(q, {});
  ASSERT_EQ(want.size(), static_cast<std::size_t>(kRuns / 10));
  EXPECT_EQ(walk(q, {}, want.size()), want);
}

TEST_F(ArchiveListing, AnOffsetSkipsThatManyMatchingRuns) {
  SessionListQuery q;
  q.newest_first = true;
  q.filter.controller = "smc";
  const auto want = expected(q, {});
  q.offset = 1000;
  q.limit = 30;
  const auto page = archive_->listBriefs(q, {});
  ASSERT_EQ(page.briefs.size(), 30u);
  for (std::size_t i = 0; i < 30; ++i) EXPECT_EQ(page.briefs[i]["id"], want[1000 + i]) << i;
  EXPECT_EQ(page.total, want.size());
}

TEST_F(ArchiveListing, ACursorBetweenTiedRunsContinuesAtTheNextId) {
  // run-00100 and run-00101 share created_at: after run-00101 (newest first) comes run-00100.
  SessionListQuery q;
  q.newest_first = true;
  q.limit = 2;
  q.after = ListPosition{1.7e9 + 50, "run-00101"};
  const auto page = archive_->listBriefs(q, {});
  ASSERT_EQ(page.briefs.size(), 2u);
  EXPECT_EQ(page.briefs[0]["id"], "run-00100");
  EXPECT_EQ(page.briefs[1]["id"], "run-00099");
  EXPECT_EQ(page.total, static_cast<std::uint64_t>(kRuns));
}

TEST_F(ArchiveListing, ThePageQueryReadsThroughTheCreationIndex) {
  SQLite::Database db(SqliteArchive::databasePath(dir_->path()).string(), SQLite::OPEN_READONLY);
  const ListingSql where = listingWhere({}, ListPosition{1.7e9 + 100, "run-00200"}, true, "[]", true);
  SQLite::Statement plan(db, "EXPLAIN QUERY PLAN SELECT id FROM runs" + where.where + listingOrder(true) + " LIMIT 50");
  where.bind(plan);
  std::string details;
  while (plan.executeStep()) details += plan.getColumn(3).getString() + "; ";
  EXPECT_NE(details.find("runs_by_creation"), std::string::npos) << details;
  EXPECT_EQ(details.find("SCAN runs;"), std::string::npos) << details;
}

TEST(ArchiveListingOldRuns, ARunWithoutAStoredBriefIsFilteredByItsDescription) {
  TempDir dir;
  const auto path = SqliteArchive::databasePath(dir.path()).string();
  {
    SQLite::Database db(path, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    migrate(db, 2);  // before briefs were stored
    db.exec("INSERT INTO runs (id, created_at, state, describe) VALUES ('old-1', 5, 'finished', "
            "'{\"id\":\"old-1\",\"controller\":\"pid\",\"scenario_name\":\"Legacy\",\"created_at\":5}')");
  }
  SqliteArchive archive({dir.path(), OpenMode::kServer});
  SessionListQuery q;
  q.limit = 10;
  q.filter.controller = "pid";
  q.filter.text = "legacy";
  const auto page = archive.listBriefs(q, {});
  ASSERT_EQ(page.briefs.size(), 1u);
  EXPECT_EQ(page.briefs[0]["id"], "old-1");
  EXPECT_EQ(page.briefs[0]["archived"], true);
  q.filter.controller = "smc";
  EXPECT_EQ(archive.listBriefs(q, {}).total, 0u);
}

}  // namespace
}  // namespace amsim::archive
