// The SQL mapping of studies (tables studies and study_rows, schema.cpp version 4). Like
// RunStore, one per connection and not thread-safe: the archive writer thread owns the
// writing one, each reader connection (reader_pool) has its own.
#pragma once

#include "server/archive/cached_statement.hpp"
#include "server/engine/run_archive.hpp"

#include <SQLiteCpp/Database.h>

#include <optional>
#include <string>
#include <vector>

namespace amsim::archive {

class StudyStore {
 public:
  explicit StudyStore(SQLite::Database& db);  // the connection must outlive the store

  // ---- writing ----
  void save(const engine::StudyRecord& study);  // insert, or update state/reason/finished
  void addRow(const std::string& id, const engine::StudyRow& row);
  void remove(const std::string& id);

  // ---- reading ----
  std::vector<engine::StudyRecord> list();  // oldest first, rows counted
  std::optional<engine::StudyRecord> find(const std::string& id);
  std::vector<engine::StudyRow> rows(const std::string& id);  // by index

 private:
  engine::StudyRecord recordOf(SQLite::Statement& q);

  CachedStatement upsert_, add_row_, remove_, list_, find_, rows_;
};

}  // namespace amsim::archive
