#include "server/archive/schema.hpp"

#include <SQLiteCpp/Transaction.h>

#include <stdexcept>
#include <string>

namespace amsim::archive {

namespace {

// Migration N takes the schema from version N-1 to N. Append; never edit a released one.
constexpr const char* kMigrations[] = {
    // 1: runs, their command logs, state transitions and sample chunks.
    R"sql(
    CREATE TABLE runs (
      id TEXT PRIMARY KEY,
      created_at REAL NOT NULL,
      state TEXT NOT NULL,
      reason TEXT NOT NULL DEFAULT '',
      t REAL NOT NULL DEFAULT 0,
      steps INTEGER NOT NULL DEFAULT 0,
      ended_at REAL,
      describe TEXT NOT NULL,
      samples_stored INTEGER NOT NULL DEFAULT 0,
      samples_dropped INTEGER NOT NULL DEFAULT 0,
      archive_error TEXT NOT NULL DEFAULT ''
    );
    CREATE INDEX runs_by_creation ON runs(created_at);
    CREATE TABLE commands (
      run_id TEXT NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
      seq INTEGER NOT NULL,
      command TEXT NOT NULL,
      PRIMARY KEY (run_id, seq)
    );
    CREATE TABLE transitions (
      run_id TEXT NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
      at REAL NOT NULL,
      state TEXT NOT NULL,
      reason TEXT NOT NULL,
      t REAL NOT NULL,
      steps INTEGER NOT NULL
    );
    CREATE INDEX transitions_by_run ON transitions(run_id);
    CREATE TABLE sample_chunks (
      run_id TEXT NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
      first_step INTEGER NOT NULL,
      last_step INTEGER NOT NULL,
      t_first REAL NOT NULL,
      t_last REAL NOT NULL,
      count INTEGER NOT NULL,
      data BLOB NOT NULL
    );
    CREATE UNIQUE INDEX chunks_by_run ON sample_chunks(run_id, first_step);
    )sql",
    // 2: which run a replay reproduces, so replays can be listed next to their original.
    R"sql(
    ALTER TABLE runs ADD COLUMN replay_of TEXT NOT NULL DEFAULT '';
    CREATE INDEX runs_by_replay_of ON runs(replay_of) WHERE replay_of <> '';
    )sql",
    // 3: the brief description (GET /api/sessions) stored beside the full one, so listing
    // thousands of runs reads no scenarios. Runs of older versions keep '' and are listed
    // from their full description.
    R"sql(
    ALTER TABLE runs ADD COLUMN brief TEXT NOT NULL DEFAULT '';
    )sql",
    // 4: the applied-control log of external-controller runs (control_codec.hpp), in
    // chunks like the samples, so an archived external run replays with no controller.
    R"sql(
    CREATE TABLE control_chunks (
      run_id TEXT NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
      first_step INTEGER NOT NULL,
      count INTEGER NOT NULL,
      data BLOB NOT NULL
    );
    CREATE UNIQUE INDEX control_chunks_by_run ON control_chunks(run_id, first_step);
    )sql",
    // 5: studies (amsim study on the server): the canonical spec, state and timestamps,
    // and one results.csv row per computed run.
    R"sql(
    CREATE TABLE studies (
      id TEXT PRIMARY KEY,
      created_at REAL NOT NULL,
      finished_at REAL,
      state TEXT NOT NULL,
      reason TEXT NOT NULL DEFAULT '',
      spec_hash TEXT NOT NULL,
      spec TEXT NOT NULL
    );
    CREATE INDEX studies_by_creation ON studies(created_at);
    CREATE TABLE study_rows (
      study_id TEXT NOT NULL REFERENCES studies(id) ON DELETE CASCADE,
      idx INTEGER NOT NULL,
      row TEXT NOT NULL,
      PRIMARY KEY (study_id, idx)
    ) WITHOUT ROWID;
    )sql",
    // 6: gaps: samples the queue had no room for while a run recorded, until a backfill
    // re-simulates and stores them (or says why it cannot: error); how many were filled.
    R"sql(
    ALTER TABLE runs ADD COLUMN backfilled INTEGER NOT NULL DEFAULT 0;
    CREATE TABLE sample_gaps (
      run_id TEXT NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
      first_step INTEGER NOT NULL,
      last_step INTEGER NOT NULL,
      count INTEGER NOT NULL,
      error TEXT NOT NULL DEFAULT '',
      PRIMARY KEY (run_id, first_step)
    ) WITHOUT ROWID;
    )sql",
    // 7: vehicles of any 6 + n coordinates. Each chunk says how many coordinates its samples
    // have (sample_codec.hpp), so it reads back on its own; chunks of earlier versions say 0,
    // their layout (the paper vehicle's 8, in blobs padded to 616 bytes a sample). The run's
    // row says it too (set with its position); earlier runs are the paper vehicle's 8.
    R"sql(
    ALTER TABLE sample_chunks ADD COLUMN coordinates INTEGER NOT NULL DEFAULT 0;
    ALTER TABLE runs ADD COLUMN coordinates INTEGER NOT NULL DEFAULT 8;
    )sql",
};
static_assert(std::size(kMigrations) == kSchemaVersion);

}  // namespace

void configureNewDatabase(SQLite::Database& db) {
  if (schemaVersion(db) != 0) return;
  // Only before the first table exists. 64 KiB pages: the writer's cost is system calls,
  // one pwrite per page into the WAL and a pread and a pwrite per page at the checkpoint,
  // so a real-time session's 30 KiB chunk costs 1 page instead of 8 (bench_archive
  // BM_ArchiveRealtimeSessions: 1.2-1.35 us of writer CPU per sample, 3.4 with 4 KiB pages).
  // (Large pages were measured as no better, or worse, while every chunk also updated its
  // run's row, rewriting a large page; the row is now updated every 2 s, archive_writer.hpp.)
  // Deleted runs give their pages back to the file system (retention). An archive created
  // before keeps its page size.
  db.exec("PRAGMA page_size = 65536");
  db.exec("PRAGMA auto_vacuum = INCREMENTAL");
}

int schemaVersion(SQLite::Database& db) { return db.execAndGet("PRAGMA user_version").getInt(); }

void migrate(SQLite::Database& db, int target) {
  int version = schemaVersion(db);
  if (version > kSchemaVersion)
    throw std::runtime_error("the archive's schema version is " + std::to_string(version) +
                             ", newer than this amsim understands (" + std::to_string(kSchemaVersion) +
                             "); use a newer amsim or another --data-dir");
  while (version < target && version < kSchemaVersion) {
    SQLite::Transaction tx(db);
    db.exec(kMigrations[version]);
    ++version;
    db.exec("PRAGMA user_version = " + std::to_string(version));
    tx.commit();
  }
}

}  // namespace amsim::archive
