// Where sessions record themselves so that runs outlive the process, and where
// the engine finds runs of earlier server processes. The engine knows only this interface;
// server/archive/ implements it on SQLite. Recording calls never block on the disk: they
// queue and return (a full queue drops that chunk of samples and says so in the run's
// archive status).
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
  // Consecutive recorded samples, in step order. Returns false when the archive dropped
  // them (queue full or archive failed).
  virtual bool appendSamples(const std::string& id, std::vector<sim::Sample>&& chunk) = 0;
  // An empty chunk to fill next, with the capacity of one the archive has written (or
  // none). Reusing written chunks keeps their memory mapped, so filling a chunk does not
  // page-fault on the simulation worker at every sample the way fresh memory does.
  virtual std::vector<sim::Sample> spareChunk() { return {}; }
  // Consecutive entries of an external-controller run's applied-control log, in step
  // order; never dropped while the run records (a replay needs all of them).
  virtual void appendControls(const std::string& id, std::vector<AppliedControl>&& chunk) = 0;
  // The final description (state, metrics, ...), after the run's last samples.
  virtual void runEnded(const std::string& id, const nlohmann::json& describe) = 0;
  // {"state": "recording"|"complete"|"failed"|"interrupted", "samples_stored",
  //  "samples_dropped", "error"?} for the "archive" field of a description.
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
