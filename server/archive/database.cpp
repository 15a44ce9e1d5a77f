#include "server/archive/database.hpp"

#include "server/archive/schema.hpp"

#include <stdexcept>
#include <string>

namespace amsim::archive {

namespace {

// Readers and the writer wait for each other's locks this long before giving up.
constexpr int kBusyTimeoutMs = 5000;

}  // namespace

std::filesystem::path databaseFile(const std::filesystem::path& dir) { return dir / "runs.db"; }

std::unique_ptr<SQLite::Database> openForWriting(const std::filesystem::path& file) {
  auto db = std::make_unique<SQLite::Database>(file.string(), SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
  db->setBusyTimeout(kBusyTimeoutMs);
  db->exec("PRAGMA foreign_keys = ON");
  configureNewDatabase(*db);
  // WAL: readers (HTTP threads, the CLI) never block the writer; NORMAL sync keeps every
  // committed batch across a process crash (kill -9) and loses at most the last batches
  // on power loss, never the database.
  const std::string journal = db->execAndGet("PRAGMA journal_mode = WAL").getString();
  if (journal != "wal") throw std::runtime_error("cannot switch to WAL journaling (got '" + journal + "')");
  db->exec("PRAGMA synchronous = NORMAL");
  migrate(*db);
  return db;
}

std::unique_ptr<SQLite::Database> openForReading(const std::filesystem::path& file, bool require_current_schema) {
  auto db = std::make_unique<SQLite::Database>(file.string(), SQLite::OPEN_READONLY);
  db->setBusyTimeout(kBusyTimeoutMs);
  if (require_current_schema) {
    const int version = schemaVersion(*db);
    if (version != kSchemaVersion)
      throw std::runtime_error("its schema version is " + std::to_string(version) + ", this amsim reads " +
                               std::to_string(kSchemaVersion) + " (open it once with `amsim serve` to migrate)");
  }
  return db;
}

}  // namespace amsim::archive
