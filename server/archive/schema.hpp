// The archive's SQLite schema and its migrations. The database records its version in
// PRAGMA user_version; opening runs every migration above it in one transaction each, so
// an archive written by an older amsim is upgraded in place, and one written by a newer
// amsim is refused rather than misread.
#pragma once

#include <SQLiteCpp/Database.h>

namespace amsim::archive {

inline constexpr int kSchemaVersion = 7;

// Brings `db` to kSchemaVersion (or to `target`, for tests of the migrations). Throws
// std::runtime_error for a database of a newer version.
void migrate(SQLite::Database& db, int target = kSchemaVersion);

int schemaVersion(SQLite::Database& db);

// Storage settings of a database that has no schema yet; call before choosing WAL.
void configureNewDatabase(SQLite::Database& db);

}  // namespace amsim::archive
