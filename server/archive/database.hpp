// Opening DIR/runs.db: the writer's connection (created and migrated on open, WAL) and
// the readers' read-only connections.
#pragma once

#include <SQLiteCpp/Database.h>

#include <filesystem>
#include <memory>

namespace amsim::archive {

std::filesystem::path databaseFile(const std::filesystem::path& dir);

// Creates the database if needed, migrates its schema and switches it to WAL with
// synchronous = NORMAL. Throws std::runtime_error or SQLite::Exception.
std::unique_ptr<SQLite::Database> openForWriting(const std::filesystem::path& file);

// A read-only connection. With `require_current_schema` an archive of another schema
// version is refused (a reader must not migrate, and must not misread).
std::unique_ptr<SQLite::Database> openForReading(const std::filesystem::path& file, bool require_current_schema);

}  // namespace amsim::archive
