// The run archive on SQLite: DIR/runs.db in WAL mode, written by one thread in
// batched transactions from a bounded in-memory queue, read by the HTTP threads and by
// `amsim runs` through their own connection. A server holds DIR/amsim.lock for as long as
// it runs, so two servers never share a data dir and the CLI can tell whether a run in
// state "running" is live or was interrupted.
#pragma once

#include "server/archive/archive_options.hpp"
#include "server/engine/run_archive.hpp"

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>

namespace SQLite {
class Database;
}

namespace amsim::archive {

class DataDirLock;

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

  // engine::RunArchive
  void runStarted(const std::string& id, const nlohmann::json& describe) override;
  void commandChanged(const std::string& id, const nlohmann::json& command) override;
  void stateChanged(const std::string& id, const engine::StateTransition& transition) override;
  bool appendSamples(const std::string& id, std::vector<sim::Sample>&& chunk) override;
  void runEnded(const std::string& id, const nlohmann::json& describe) override;
  nlohmann::json status(const std::string& id) const override;
  std::vector<nlohmann::json> briefs() const override;
  std::optional<nlohmann::json> describe(const std::string& id) const override;
  bool contains(const std::string& id) const override;
  std::optional<nlohmann::json> commands(const std::string& id) const override;
  std::optional<io::SampleSet> samples(const std::string& id, const engine::SampleQuery& query) const override;
  bool remove(const std::string& id) override;
  nlohmann::json stats() const override;
  engine::LatenessHistogram writeLatency() const override;

  // Every archived sample of a run in [from, to], in step order (the CLI's export).
  std::optional<std::vector<sim::Sample>> loadSamples(const std::string& id, double from, double to) const;

 private:
  enum class Kind { kStart, kCommand, kState, kSamples, kEnd, kRemove };
  struct Record {
    Kind kind;
    std::string id;
    nlohmann::json json;
    std::vector<sim::Sample> samples;
  };
  struct RunStatus {
    std::uint64_t stored = 0;
    std::uint64_t dropped = 0;
    bool end_written = false;  // the final description is committed: the run is whole
    std::string error;         // non-empty once a write for this run failed
  };

  void openDatabase();
  void markInterrupted();
  void enqueue(Record record);
  void writerLoop();
  void writeBatch(std::deque<Record>& batch);
  void apply(const Record& record);
  void failBatch(const std::deque<Record>& batch, const std::string& message);
  void enforceRetention();
  std::optional<nlohmann::json> runJson(const std::string& id) const;
  nlohmann::json statusJson(const std::string& db_state, const RunStatus* live, std::uint64_t stored,
                            std::uint64_t dropped, const std::string& error) const;

  const ArchiveOptions options_;
  // Declared first so that it is released last, after the database is closed.
  std::unique_ptr<DataDirLock> lock_;  // held by a server
  bool server_running_ = false;
  std::size_t interrupted_at_open_ = 0;

  std::unique_ptr<SQLite::Database> writer_db_;  // the writer thread's (server mode)
  mutable std::mutex reader_mutex_;
  std::unique_ptr<SQLite::Database> reader_db_;

  mutable std::mutex mutex_;  // guards everything below
  std::condition_variable wake_writer_;
  std::condition_variable written_;
  std::deque<Record> queue_;
  std::size_t queued_samples_ = 0;
  std::uint64_t enqueued_ = 0;  // records ever queued
  std::uint64_t done_ = 0;      // records written or failed
  bool stopping_ = false;
  std::uint64_t flush_requested_ = 0;  // records to write without waiting for the interval
  std::map<std::string, RunStatus> live_;  // runs recorded by this process
  std::set<std::string> deleted_;          // removal queued, not yet written
  std::uint64_t samples_written_ = 0, samples_dropped_ = 0, batches_ = 0, errors_ = 0;
  std::uint64_t retention_deleted_ = 0;
  std::string last_error_;
  engine::LatenessHistogram write_latency_;

  std::set<std::string> known_;  // writer thread only: runs present in the database
  std::chrono::steady_clock::time_point retention_checked_{};
  std::thread writer_;
};

}  // namespace amsim::archive
