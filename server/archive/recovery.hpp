// A damaged archive at start (a truncated or partly overwritten runs.db): the server moves
// the file aside, never writing to it, builds a fresh archive and copies into it every run
// and study that still reads back. A sample chunk that cannot be read becomes a gap (so
// the backfill re-simulates it once the run has ended); a run whose row, command log or
// control log cannot be read is lost, and named. What was recovered and what was not is
// logged (archive_damaged, archive_recovered) and shown in /api/stats (archive.recovery).
#pragma once

#include <nlohmann/json.hpp>

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace amsim::archive {

struct RecoveryReport {
  std::string problem;                     // what the check found
  std::filesystem::path damaged_file;      // where the damaged file was moved
  std::size_t runs_recovered = 0, chunks_lost = 0, studies_recovered = 0;
  std::vector<std::string> runs_lost, studies_lost;

  nlohmann::json toJson() const;
};

// Checks the database (PRAGMA quick_check on a read-only connection). Returns nullopt when
// it is sound or absent. A file that is not an SQLite database at all, or is of another
// schema version, is left alone (opening it then fails with a clear error). Otherwise
// recovers as above and returns what it did. Throws std::runtime_error when it cannot
// move the file or build the new one.
std::optional<RecoveryReport> recoverIfDamaged(const std::filesystem::path& file);

}  // namespace amsim::archive
