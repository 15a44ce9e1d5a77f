#include "server/archive/recovery.hpp"

#include "server/archive/database.hpp"
#include "server/archive/schema.hpp"
#include "server/engine/run_record.hpp"
#include "server/log/log.hpp"

#include <SQLiteCpp/Exception.h>
#include <SQLiteCpp/Statement.h>

#include <sqlite3.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <fstream>
#include <cmath>
#include <string>

namespace amsim::archive {

namespace fs = std::filesystem;
using nlohmann::json;

json RecoveryReport::toJson() const {
  return {{"problem", problem},
          {"damaged_file", damaged_file.string()},
          {"runs_recovered", runs_recovered},
          {"runs_lost", runs_lost},
          {"chunks_lost", chunks_lost},
          {"studies_recovered", studies_recovered},
          {"studies_lost", studies_lost}};
}

namespace {

// The check's first complaint, or "" when the file is sound.
std::string checkProblem(const fs::path& file, int& version) {
  SQLite::Database db(file.string(), SQLite::OPEN_READONLY);
  version = schemaVersion(db);
  SQLite::Statement check(db, "PRAGMA quick_check(5)");
  std::string problem;
  while (check.executeStep()) {
    const std::string line = check.getColumn(0).getString();
    if (line == "ok") return "";
    problem += (problem.empty() ? "" : "; ") + line;
  }
  return problem;
}

// The schema version from the file's header (user_version, big-endian at offset 60), read
// without SQLite, which refuses a file shorter than its header says; -1 if the file is not
// an SQLite database.
int headerVersion(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  unsigned char header[64] = {};
  if (!in.read(reinterpret_cast<char*>(header), sizeof header)) return -1;
  if (std::memcmp(header, "SQLite format 3", 16) != 0) return -1;
  return static_cast<int>((std::uint32_t{header[60]} << 24) | (std::uint32_t{header[61]} << 16) |
                          (std::uint32_t{header[62]} << 8) | std::uint32_t{header[63]});
}

std::vector<std::string> ids(SQLite::Database& db, const char* sql) {
  std::vector<std::string> out;
  SQLite::Statement q(db, sql);
  while (q.executeStep()) out.push_back(q.getColumn(0).getString());
  return out;
}

// Runs `body` in a transaction of its own; false (and rolled back) when it throws. SQLite
// rolls a transaction back by itself on some errors (a corrupt page), so each attempt is
// its own transaction rather than a savepoint of a larger one.
template <class Body>
bool attempt(SQLite::Database& db, Body&& body) {
  db.exec("BEGIN");
  try {
    body();
    db.exec("COMMIT");
    return true;
  } catch (const SQLite::Exception&) {
    if (!sqlite3_get_autocommit(db.getHandle())) db.exec("ROLLBACK");
    return false;
  }
}

void execFor(SQLite::Database& db, const char* sql, const std::string& id) {
  SQLite::Statement q(db, sql);
  q.bind(1, id);
  q.exec();
}

// Copies one run from `old` (attached); false when its row, command log, transitions or
// control log cannot be read. A sample chunk that cannot be read becomes a gap.
bool copyRun(SQLite::Database& db, const std::string& id, std::size_t& chunks_lost) {
  const bool whole = attempt(db, [&] {
    for (const char* sql : {"INSERT INTO main.runs SELECT * FROM old.runs WHERE id = ?",
                            "INSERT INTO main.commands SELECT * FROM old.commands WHERE run_id = ?",
                            "INSERT INTO main.transitions SELECT * FROM old.transitions WHERE run_id = ?",
                            "INSERT INTO main.control_chunks SELECT * FROM old.control_chunks WHERE run_id = ?",
                            "INSERT INTO main.sample_gaps SELECT * FROM old.sample_gaps WHERE run_id = ?"})
      execFor(db, sql, id);
  });
  if (!whole) return false;
  std::vector<std::array<std::int64_t, 3>> chunks;
  const bool listed = attempt(db, [&] {
    SQLite::Statement list(db,
                           "SELECT first_step, last_step, count FROM old.sample_chunks WHERE run_id = ? ORDER BY first_step");
    list.bind(1, id);
    while (list.executeStep())
      chunks.push_back({list.getColumn(0).getInt64(), list.getColumn(1).getInt64(), list.getColumn(2).getInt64()});
  });
  if (!listed) {
    // Which chunks it had is unknown: every sample of it is a gap, from step 0 to where the
    // run ended (its row), at its archive rate (its description).
    chunks.clear();
    SQLite::Statement row(db, "SELECT steps, describe FROM main.runs WHERE id = ?");
    row.bind(1, id);
    if (!row.executeStep()) return false;
    const std::int64_t steps = row.getColumn(0).getInt64();
    const json describe = json::parse(row.getColumn(1).getString(), nullptr, false);
    std::int64_t every = 1;
    if (describe.is_object() && describe.contains("archive") && describe["archive"].is_object())
      every = std::max<std::int64_t>(1, describe["archive"].value("every_steps", std::int64_t{1}));
    chunks.push_back({0, steps / every * every, steps / every + 1});
    // Nothing of it is copied: the loop below makes it the gap.
  }
  for (const auto& [first, last, count] : chunks) {
    const bool copied = listed && attempt(db, [&] {
      SQLite::Statement copy(db, "INSERT INTO main.sample_chunks SELECT * FROM old.sample_chunks WHERE run_id = ? AND first_step = ?");
      copy.bind(1, id);
      copy.bind(2, first);
      copy.exec();
    });
    if (copied) continue;
    // Its samples are a gap now: re-simulated once the run has ended.
    attempt(db, [&, first = first, last = last, count = count] {
      SQLite::Statement gap(db, "INSERT OR REPLACE INTO main.sample_gaps (run_id, first_step, last_step, count) VALUES (?, ?, ?, ?)");
      gap.bind(1, id);
      gap.bind(2, first);
      gap.bind(3, last);
      gap.bind(4, count);
      gap.exec();
      SQLite::Statement fix(db, "UPDATE main.runs SET samples_stored = MAX(0, samples_stored - ?), "
                                "samples_dropped = samples_dropped + ? WHERE id = ?");
      fix.bind(1, count);
      fix.bind(2, count);
      fix.bind(3, id);
      fix.exec();
    });
    ++chunks_lost;
  }
  return true;
}

bool copyStudy(SQLite::Database& db, const std::string& id) {
  return attempt(db, [&] {
    execFor(db, "INSERT INTO main.studies SELECT * FROM old.studies WHERE id = ?", id);
    execFor(db, "INSERT INTO main.study_rows SELECT * FROM old.study_rows WHERE study_id = ?", id);
  });
}

}  // namespace

std::optional<RecoveryReport> recoverIfDamaged(const fs::path& file) {
  if (!fs::exists(file)) return std::nullopt;
  RecoveryReport report;
  int version = 0;
  try {
    report.problem = checkProblem(file, version);
  } catch (const SQLite::Exception& e) {
    // Not a database at all ("file is not a database"): left for the open to refuse.
    const int code = e.getErrorCode() & 0xff;
    if (code == SQLITE_NOTADB || code == SQLITE_BUSY || code == SQLITE_LOCKED) return std::nullopt;
    report.problem = e.what();
    version = headerVersion(file);
  }
  if (report.problem.empty()) return std::nullopt;
  if (version != kSchemaVersion) return std::nullopt;  // another version: not ours to rebuild

  log::error("archive_damaged", {{"file", file.string()}, {"problem", report.problem}});
  // Moved aside, with its WAL (which may hold committed batches), never written to.
  const std::string stamp = std::to_string(static_cast<long long>(std::floor(engine::unixNow())));
  report.damaged_file = file.string() + ".damaged-" + stamp;
  fs::rename(file, report.damaged_file);
  std::error_code ec;
  if (fs::exists(file.string() + "-wal")) fs::rename(file.string() + "-wal", report.damaged_file.string() + "-wal");
  fs::remove(file.string() + "-shm", ec);

  // Read through a scratch copy, so that not even SQLite's own housekeeping (a WAL
  // checkpoint when the copy is detached) touches the damaged file.
  const fs::path scratch = file.string() + ".recovering";
  fs::copy_file(report.damaged_file, scratch, fs::copy_options::overwrite_existing);
  if (fs::exists(report.damaged_file.string() + "-wal"))
    fs::copy_file(report.damaged_file.string() + "-wal", scratch.string() + "-wal", fs::copy_options::overwrite_existing);
  struct RemoveScratch {
    fs::path path;
    ~RemoveScratch() {
      std::error_code ignored;
      for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(path.string() + suffix, ignored);
    }
  } remove_scratch{scratch};
  auto db = openForWriting(file);
  // Lets SQLite read a file shorter than its header says (truncated) up to where it ends,
  // instead of refusing it whole; reset before the connection is used for anything else.
  db->exec("PRAGMA writable_schema = ON");
  {
    SQLite::Statement attach(*db, "ATTACH DATABASE ? AS old");
    attach.bind(1, scratch.string());
    attach.exec();
  }
  std::vector<std::string> run_ids, study_ids;
  try {
    run_ids = ids(*db, "SELECT id FROM old.runs ORDER BY created_at");
  } catch (const SQLite::Exception&) {
    // The runs table itself is damaged: whatever rows it still yields one by one.
    try {
      run_ids = ids(*db, "SELECT id FROM old.runs");
    } catch (const SQLite::Exception& e) {
      report.runs_lost.push_back(std::string("(the run list cannot be read: ") + e.what() + ")");
    }
  }
  for (const auto& id : run_ids) {
    if (copyRun(*db, id, report.chunks_lost)) ++report.runs_recovered;
    else report.runs_lost.push_back(id);
  }
  try {
    study_ids = ids(*db, "SELECT id FROM old.studies");
  } catch (const SQLite::Exception& e) {
    report.studies_lost.push_back(std::string("(the study list cannot be read: ") + e.what() + ")");
  }
  for (const auto& id : study_ids) {
    if (copyStudy(*db, id)) ++report.studies_recovered;
    else report.studies_lost.push_back(id);
  }
  db->exec("DETACH DATABASE old");
  db->exec("PRAGMA writable_schema = OFF");
  log::warn("archive_recovered", report.toJson());
  return report;
}

}  // namespace amsim::archive
