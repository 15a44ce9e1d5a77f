// The run archive on SQLite: DIR/runs.db in WAL mode, written by one thread in
// batched transactions from a bounded in-memory queue, read by the HTTP threads and by
// `amsim runs` through read-only connections of their own (reader_pool). A server holds DIR/amsim.lock for as long as
// it runs, so two servers never share a data dir and the CLI can tell whether a run in
// state "running" is live or was interrupted.
//
// SqliteArchive puts together the parts, one concern each: the data dir's lock
// (data_dir_lock), opening and migrating the database (database, schema), the queue and
// its writer thread (archive_writer), the SQL mapping of runs (run_store), retention
// (retention) and the JSON an archived run reads back as (run_views).
#pragma once

#include "server/archive/archive_options.hpp"
#include "server/archive/recovery.hpp"
#include "server/engine/run_archive.hpp"

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace amsim::archive {

class ArchiveWriter;
class DataDirLock;
class ReaderPool;
class RunStore;

class SqliteArchive final : public engine::RunArchive {
 public:
  // Throws ArchiveError with a message naming the directory and the cause (read-only,
  // no space, in use by another server, newer schema, not a database, ...).
  explicit SqliteArchive(const ArchiveOptions& options);
  // Writes everything queued, then closes.
  ~SqliteArchive() override;
  SqliteArchive(const SqliteArchive&) = delete;
  SqliteArchive& operator=(const SqliteArchive&) = delete;

  static std::filesystem::path databasePath(const std::filesystem::path& dir);

  // Blocks until every record queued before the call is written (or failed).
  void flush() override;
  // Whether a server holds the data dir (always true for an archive opened by a server).
  bool serverRunning() const { return server_running_; }
  const std::filesystem::path& dir() const { return options_.dir; }
  // Runs the server marked interrupted when it opened the archive.
  std::size_t interruptedAtOpen() const { return interrupted_at_open_; }
  // What was recovered from a damaged database at open (recovery.hpp); nullopt if sound.
  const std::optional<RecoveryReport>& recovery() const { return recovery_; }

  // engine::RunArchive
  void runStarted(const std::string& id, const nlohmann::json& describe) override;
  void commandChanged(const std::string& id, const nlohmann::json& command) override;
  void stateChanged(const std::string& id, const engine::StateTransition& transition) override;
  bool appendSamples(const std::string& id, std::vector<sim::Sample>&& chunk) override;
  void sampleGap(const std::string& id, const engine::SampleGap& gap) override;
  std::vector<sim::Sample> spareChunk() override;
  void appendControls(const std::string& id, std::vector<engine::AppliedControl>&& chunk) override;
  void runEnded(const std::string& id, const nlohmann::json& describe) override;
  nlohmann::json status(const std::string& id) const override;
  std::vector<nlohmann::json> briefs() const override;
  engine::ArchivedBriefs listBriefs(const engine::SessionListQuery& query,
                                    const std::set<std::string>& excluded) const override;
  std::optional<nlohmann::json> describe(const std::string& id) const override;
  bool contains(const std::string& id) const override;
  std::optional<nlohmann::json> commands(const std::string& id) const override;
  std::optional<std::vector<engine::AppliedControl>> controls(const std::string& id) const override;
  std::optional<io::SampleSet> samples(const std::string& id, const engine::SampleQuery& query) const override;
  bool remove(const std::string& id) override;
  std::vector<std::string> runsToBackfill() const override;
  std::vector<engine::SampleGap> gaps(const std::string& id) const override;
  std::vector<sim::Sample> storedSamples(const std::string& id, std::uint64_t first_step,
                                         std::uint64_t last_step) const override;
  void fillGap(const std::string& id, const engine::SampleGap& gap, std::vector<sim::Sample>&& samples) override;
  void refuseGap(const std::string& id, const engine::SampleGap& gap, const std::string& reason) override;
  nlohmann::json stats() const override;
  engine::LatenessHistogram writeLatency() const override;
  void studySaved(const engine::StudyRecord& study) override;
  void studyRowsAdded(const std::string& id, std::vector<engine::StudyRow>&& rows) override;
  void studyRemoved(const std::string& id) override;
  std::vector<engine::StudyRecord> studies() const override;
  std::optional<engine::StudyRecord> study(const std::string& id) const override;
  std::vector<engine::StudyRow> studyRows(const std::string& id) const override;

  // Every archived sample of a run in [from, to], in step order (the CLI's export).
  std::optional<std::vector<sim::Sample>> loadSamples(const std::string& id, double from, double to) const;

 private:
  std::optional<nlohmann::json> runJson(const std::string& id) const;

  const ArchiveOptions options_;
  // Declared first so that it is released last, after the database is closed.
  std::unique_ptr<DataDirLock> lock_;  // held by a server
  bool server_running_ = false;
  std::size_t interrupted_at_open_ = 0;
  std::optional<RecoveryReport> recovery_;

  std::unique_ptr<RunStore> maintenance_store_;  // kMaintain: remove() writes through it at once
  std::unique_ptr<ReaderPool> readers_;
  // Declared last so that it is stopped (and everything queued written) first.
  std::unique_ptr<ArchiveWriter> writer_;
};

}  // namespace amsim::archive
