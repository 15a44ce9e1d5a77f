// The SQL mapping of runs: how a run's records become rows of runs, commands, transitions
// and sample_chunks (schema.cpp), and how they are read back. One RunStore per
// connection; it is not thread-safe (the writer thread owns the writing one, and each
// of the readers' connections, reader_pool.hpp, its own). Statements that run once per
// record or per read are prepared once and reused.
#pragma once

#include "server/archive/cached_statement.hpp"
#include "server/engine/applied_control.hpp"
#include "server/engine/run_archive.hpp"
#include "server/engine/session_list.hpp"
#include "sim/sample.hpp"

#include <nlohmann/json.hpp>
#include <SQLiteCpp/Database.h>

#include <cstdint>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace amsim::archive {

// What a run's row says of where it is; newer than its stored description until the run
// has ended (the final description is written last).
struct RunPosition {
  std::string state, reason;
  double t = 0.0;
  std::int64_t steps = 0;
  bool ended = false;  // the final description is stored
};

// A run's row as a description read needs it.
struct StoredRun {
  std::string describe;  // the stored description, JSON text
  RunPosition position;
  std::int64_t samples_stored = 0, samples_dropped = 0, backfilled = 0;
  std::string archive_error;
  std::vector<engine::SampleGap> gaps;  // open or refused, in step order
  std::int64_t commands = 0;  // command log entries stored
  int coordinates = kDof;     // the vehicle's 6 + n (as of its last position; 8 before schema 7)
};

// A run's row as a listing needs it.
struct StoredBrief {
  std::string id;
  std::string brief;  // JSON text; empty for runs archived before schema version 3
  RunPosition position;
};

class RunStore {
 public:
  explicit RunStore(std::unique_ptr<SQLite::Database> db);
  ~RunStore();
  RunStore(const RunStore&) = delete;
  RunStore& operator=(const RunStore&) = delete;

  // For transactions around several writes.
  SQLite::Database& database() { return *db_; }

  // ---- writing ----
  void insertRun(const std::string& id, const nlohmann::json& describe);
  void putCommand(const std::string& id, const nlohmann::json& command);
  // `transition` as a transition list shows it; the run's row takes its state and reason.
  void addTransition(const std::string& id, const nlohmann::json& transition);
  // Stores the chunk; the run's row is not touched (addPosition).
  void addSampleChunk(const std::string& id, const std::vector<sim::Sample>& samples);
  // Brings the row up to its chunks: `samples` more stored, the last at (t, steps), of a
  // vehicle with `coordinates` coordinates.
  void addPosition(const std::string& id, std::uint64_t samples, double t, std::uint64_t steps, int coordinates);
  // A gap (run_archive.hpp) and the samples it lost, counted in samples_dropped.
  void addGap(const std::string& id, const engine::SampleGap& gap);
  // A backfill's samples for a gap: stored in chunks, the gap closed, counted as stored
  // and backfilled. Returns false when the run or the gap is gone (nothing written).
  bool fillGap(const std::string& id, const engine::SampleGap& gap, const std::vector<sim::Sample>& samples);
  void refuseGap(const std::string& id, const engine::SampleGap& gap, const std::string& reason);
  // The first error of a run whose writes failed, kept with its row.
  void setArchiveError(const std::string& id, const std::string& error);
  void addControlChunk(const std::string& id, const std::vector<engine::AppliedControl>& controls);
  void endRun(const std::string& id, const nlohmann::json& describe);
  // The one way a run leaves the archive: its commands, transitions and samples go with
  // it (ON DELETE CASCADE). The freed pages stay in the file until releaseFreePages().
  void deleteRun(const std::string& id);
  void releaseFreePages();
  // Runs still running or paused belong to a process that died (the caller holds the
  // lock): they end, interrupted, at their last stored sample. Returns how many.
  std::size_t markLiveRunsInterrupted();
  std::set<std::string> runIds();
  // The ended run created first, the one retention deletes next.
  std::optional<std::string> oldestEndedRun();

  // ---- reading ----
  bool hasRun(const std::string& id);
  std::optional<StoredRun> run(const std::string& id);
  std::vector<StoredBrief> briefs();  // oldest first
  // The rows of a listing page (engine/session_list.hpp): the query's filter, order,
  // cursor, offset and limit as one SQL query over the created_at index, without the runs named in
  // `excluded_ids` (a JSON array of ids). `server_running` as in run_views: without a
  // server, runs stored as live count as interrupted.
  std::vector<StoredBrief> selectBriefs(const engine::SessionListQuery& query, const std::string& excluded_ids,
                                        bool server_running);
  // How many rows match that filter, wherever the cursor is.
  std::int64_t countBriefs(const engine::SessionFilter& filter, const std::string& excluded_ids, bool server_running);
  std::vector<std::string> commandTexts(const std::string& id);  // in seq order, JSON text
  // Every stored sample of the run in the chunks that overlap [from, to], in step order.
  std::vector<sim::Sample> samplesBetween(const std::string& id, double from, double to);
  // The run's applied-control log, in step order (empty for a built-in law's run).
  std::vector<engine::AppliedControl> controls(const std::string& id);
  std::vector<engine::SampleGap> gaps(const std::string& id);
  // Ended or interrupted runs with gaps that no backfill has refused.
  std::vector<std::string> runsToBackfill();
  // Stored samples with first_step <= step <= last_step, in step order.
  std::vector<sim::Sample> samplesBetweenSteps(const std::string& id, std::uint64_t first_step,
                                               std::uint64_t last_step);

  std::uint64_t fileBytes();  // every page of the database
  std::uint64_t usedBytes();  // pages that hold data (free pages not counted)
  std::int64_t runCount();
  // Gaps still open and gaps a backfill refused, over all runs.
  std::pair<std::int64_t, std::int64_t> gapCounts();

 private:
  std::int64_t pragma(const char* name);
  void insertChunk(const std::string& id, const sim::Sample* first, std::size_t n);

  // Declared first so that it outlives the statements prepared on it.
  std::unique_ptr<SQLite::Database> db_;
  CachedStatement insert_run_, put_command_, add_transition_, set_state_, add_chunk_, set_position_, end_run_,
      delete_run_, oldest_ended_, has_run_, read_run_, read_briefs_, read_commands_, read_chunks_, add_control_chunk_,
      read_control_chunks_, add_gap_, count_dropped_, close_gap_, count_backfilled_, refuse_gap_, set_error_,
      read_gaps_, runs_to_backfill_, read_chunks_by_step_;
};

}  // namespace amsim::archive
