#include "server/archive/study_store.hpp"

#include "server/io/json_text.hpp"

#include <SQLiteCpp/VariadicBind.h>

namespace amsim::archive {

// The columns a StudyRecord reads (recordOf), as a macro so that the statements stay
// string literals (CachedStatement keeps the pointer).
#define AMSIM_STUDY_COLUMNS \
  "id, state, reason, created_at, COALESCE(finished_at, 0), spec_hash, spec, " \
  "(SELECT COUNT(*) FROM study_rows WHERE study_id = studies.id)"

StudyStore::StudyStore(SQLite::Database& db)
    : upsert_(db,
              "INSERT INTO studies (id, created_at, finished_at, state, reason, spec_hash, spec) "
              "VALUES (?, ?, NULLIF(?, 0), ?, ?, ?, ?) ON CONFLICT(id) DO UPDATE SET "
              "state = excluded.state, reason = excluded.reason, finished_at = excluded.finished_at"),
      add_row_(db, "INSERT OR REPLACE INTO study_rows (study_id, idx, row) VALUES (?, ?, ?)"),
      remove_(db, "DELETE FROM studies WHERE id = ?"),
      list_(db, "SELECT " AMSIM_STUDY_COLUMNS " FROM studies ORDER BY created_at"),
      find_(db, "SELECT " AMSIM_STUDY_COLUMNS " FROM studies WHERE id = ?"),
      rows_(db, "SELECT idx, row FROM study_rows WHERE study_id = ? ORDER BY idx") {}

void StudyStore::save(const engine::StudyRecord& s) {
  auto q = upsert_.use();
  SQLite::bind(*q, s.id, s.created, s.finished, s.state, s.reason, s.spec_hash, io::toText(s.spec));
  q->exec();
}

void StudyStore::addRow(const std::string& id, const engine::StudyRow& row) {
  auto q = add_row_.use();
  SQLite::bind(*q, id, static_cast<std::int64_t>(row.index), row.text);
  q->exec();
}

void StudyStore::remove(const std::string& id) {
  auto q = remove_.use();
  SQLite::bind(*q, id);
  q->exec();
}

engine::StudyRecord StudyStore::recordOf(SQLite::Statement& q) {
  engine::StudyRecord s;
  s.id = q.getColumn(0).getString();
  s.state = q.getColumn(1).getString();
  s.reason = q.getColumn(2).getString();
  s.created = q.getColumn(3).getDouble();
  s.finished = q.getColumn(4).getDouble();
  s.spec_hash = q.getColumn(5).getString();
  s.spec = nlohmann::json::parse(q.getColumn(6).getString(), nullptr, false);
  s.rows = static_cast<std::uint64_t>(q.getColumn(7).getInt64());
  return s;
}

std::vector<engine::StudyRecord> StudyStore::list() {
  std::vector<engine::StudyRecord> out;
  auto q = list_.use();
  while (q->executeStep()) out.push_back(recordOf(*q));
  return out;
}

std::optional<engine::StudyRecord> StudyStore::find(const std::string& id) {
  auto q = find_.use();
  SQLite::bind(*q, id);
  if (!q->executeStep()) return std::nullopt;
  return recordOf(*q);
}

std::vector<engine::StudyRow> StudyStore::rows(const std::string& id) {
  std::vector<engine::StudyRow> out;
  auto q = rows_.use();
  SQLite::bind(*q, id);
  while (q->executeStep())
    out.push_back({static_cast<std::uint64_t>(q->getColumn(0).getInt64()), q->getColumn(1).getString()});
  return out;
}

}  // namespace amsim::archive
