// Where sessions record themselves so that runs outlive the process, and where
// the engine finds runs of earlier server processes. The engine knows only this interface;
// server/archive/ implements it on SQLite. Recording calls never block on the disk nor on
// a lock the writer holds: they queue and return. A chunk of samples the queue has no room
// for is refused; the session records it as a gap (sampleGap), the run's archive status
// says "incomplete" and lists it, and once the run has ended the engine fills it by
// re-simulating the run (engine/archive_backfill) and hands the samples over (fillGap).
#pragma once

#include "server/engine/applied_control.hpp"
#include "server/engine/lateness_histogram.hpp"
#include "server/engine/run_record.hpp"
#include "server/engine/sample_query.hpp"
#include "server/engine/session_list.hpp"
#include "server/io/sample_set.hpp"
#include "sim/sample.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace amsim::engine {

// A study as the archive keeps it: what StudyService needs to list it, serve its
// results and resume it after a restart.
struct StudyRecord {
  std::string id;
  std::string state;   // running, finished, cancelled, failed
  std::string reason;  // why it failed or was cancelled; may be empty
  double created = 0.0;    // unix seconds
  double finished = 0.0;   // unix seconds; 0 while running
  std::string spec_hash;
  nlohmann::json spec;     // the canonical spec
  std::uint64_t rows = 0;  // rows stored (when listed)
};

// Consecutive archived samples (steps first_step, first_step + every, ..., last_step) that
// the archive could not take while the run recorded. `error` says why a backfill refused
// to fill it ("" while it is open).
struct SampleGap {
  std::uint64_t first_step = 0;
  std::uint64_t last_step = 0;
  std::uint64_t samples = 0;
  std::string error;
};

// One results.csv row of a study's run, without its line end.
struct StudyRow {
  std::uint64_t index = 0;
  std::string text;
};

class RunArchive {
 public:
  virtual ~RunArchive() = default;

  // --- recording (session side; thread-safe, non-blocking) ---
  // The run as GET /api/sessions/{id} shows it at creation; it holds the scenario and the
  // run options that a replay needs.
  virtual void runStarted(const std::string& id, const nlohmann::json& describe) = 0;
  // A command log entry, when logged and again when its status changes (same seq).
  virtual void commandChanged(const std::string& id, const nlohmann::json& command) = 0;
  virtual void stateChanged(const std::string& id, const StateTransition& transition) = 0;
  // Consecutive recorded samples, in step order. Returns false when the archive refused
  // them (its queue is full, or the run's archive has failed); the chunk is then the
  // caller's to report as a gap.
  virtual bool appendSamples(const std::string& id, std::vector<sim::Sample>&& chunk) = 0;
  // Samples the archive refused: stored with the run, shown in its status, filled by a
  // backfill after the run ends. Never refused itself.
  virtual void sampleGap(const std::string& id, const SampleGap& gap) = 0;
  // An empty chunk to fill next, with the capacity of one the archive has written (or
  // none). Reusing written chunks keeps their memory mapped, so filling a chunk does not
  // page-fault on the simulation worker at every sample the way fresh memory does.
  virtual std::vector<sim::Sample> spareChunk() { return {}; }
  // Consecutive entries of an external-controller run's applied-control log, in step
  // order; never dropped while the run records (a replay needs all of them).
  virtual void appendControls(const std::string& id, std::vector<AppliedControl>&& chunk) = 0;
  // The final description (state, metrics, ...), after the run's last samples.
  virtual void runEnded(const std::string& id, const nlohmann::json& describe) = 0;
  // {"state": "recording"|"incomplete"|"complete"|"failed"|"interrupted", "samples_stored",
  //  "samples_dropped", "gaps"?, "backfilled"?, "error"?} for the "archive" field of a
  //  description; "complete" only when every sample of the ended run is stored.
  virtual nlohmann::json status(const std::string& id) const = 0;
  // Blocks until everything recorded so far is written (or has failed).
  virtual void flush() = 0;

  // --- reading (runs of earlier processes and of this one) ---
  // Brief descriptions (as GET /api/sessions lists them) of every archived run, oldest first.
  virtual std::vector<nlohmann::json> briefs() const = 0;
  // One page of the archived runs for GET /api/sessions: the briefs matching the query's
  // filter (its `archived` aside), in its order, after its cursor, past its offset, at most
  // its limit, and how many match in all; runs named in `excluded` (the live sessions,
  // which the manager lists itself) are neither listed nor counted. Reads only that page's
  // rows (and steps over the offset's).
  virtual ArchivedBriefs listBriefs(const SessionListQuery& query, const std::set<std::string>& excluded) const = 0;
  virtual std::optional<nlohmann::json> describe(const std::string& id) const = 0;
  // Whether the archive has (or is about to write) a run with this id; cheaper than describe.
  virtual bool contains(const std::string& id) const = 0;
  virtual std::optional<nlohmann::json> commands(const std::string& id) const = 0;
  // The applied-control log of an archived run (empty for a built-in law's run); nullopt
  // if the run is unknown.
  virtual std::optional<std::vector<AppliedControl>> controls(const std::string& id) const = 0;
  // The samples of an archived run that the query picks; nullopt if the run is unknown.
  virtual std::optional<io::SampleSet> samples(const std::string& id, const SampleQuery& query) const = 0;
  // Deletes a run and its samples; false if the archive has no such run.
  virtual bool remove(const std::string& id) = 0;

  // --- backfill (engine/archive_backfill; a thread of its own, which may block) ---
  // Runs that have ended (or were interrupted) with gaps no backfill has refused yet.
  virtual std::vector<std::string> runsToBackfill() const = 0;
  // The run's gaps still open or refused, in step order.
  virtual std::vector<SampleGap> gaps(const std::string& id) const = 0;
  // The stored samples with first_step <= step <= last_step, in step order.
  virtual std::vector<sim::Sample> storedSamples(const std::string& id, std::uint64_t first_step,
                                                 std::uint64_t last_step) const = 0;
  // Writes the missing samples of a gap (every one of them, in step order) and closes
  // it in the same transaction; never refused for want of queue room.
  virtual void fillGap(const std::string& id, const SampleGap& gap, std::vector<sim::Sample>&& samples) = 0;
  // Records why the gap cannot be filled; the run stays "incomplete" and says so.
  virtual void refuseGap(const std::string& id, const SampleGap& gap, const std::string& reason) = 0;

  // --- studies (queued like runs; thread-safe, non-blocking) ---
  // Inserts the study or updates its state, reason and finished time.
  virtual void studySaved(const StudyRecord& study) = 0;
  virtual void studyRowsAdded(const std::string& id, std::vector<StudyRow>&& rows) = 0;
  // Deletes the study and its rows.
  virtual void studyRemoved(const std::string& id) = 0;
  // Every archived study, oldest first, with its stored row count.
  virtual std::vector<StudyRecord> studies() const = 0;
  virtual std::optional<StudyRecord> study(const std::string& id) const = 0;
  // Its rows in index order; empty for an unknown study.
  virtual std::vector<StudyRow> studyRows(const std::string& id) const = 0;

  // Archive-wide figures for /metrics and /api/stats, and the distribution of the time
  // one batch of writes (a transaction) took.
  virtual nlohmann::json stats() const = 0;
  virtual LatenessHistogram writeLatency() const = 0;
};

}  // namespace amsim::engine
