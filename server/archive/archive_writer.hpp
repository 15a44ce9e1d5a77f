// The recording side of the archive: a bounded in-memory queue that recording calls fill
// and return from (the simulation never waits on the disk), and one writer thread that
// takes everything queued every batch_interval and writes it in one transaction. When a
// transaction fails, the runs in it are marked failed with the error and their later
// records are not written, so no half-recorded run looks whole.
#pragma once

#include "server/archive/archive_options.hpp"
#include "server/archive/run_store.hpp"
#include "server/archive/run_views.hpp"
#include "server/archive/study_store.hpp"
#include "server/engine/lateness_histogram.hpp"
#include "sim/sample.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

namespace amsim::archive {

class ArchiveWriter {
 public:
  struct Counters {
    std::size_t queue_records = 0, queue_samples = 0;
    std::uint64_t samples_written = 0, samples_dropped = 0, batches = 0, errors = 0, retention_deleted = 0;
    std::string last_error;
  };

  // Takes the store the writer thread will own. Without one (archives opened to read or
  // to delete by hand) nothing is written: records are only queued and flush() returns
  // at once.
  ArchiveWriter(const ArchiveOptions& options, std::unique_ptr<RunStore> store);
  // Starts the writer thread (with a store only).
  void start();
  // Writes everything queued, then stops the thread.
  ~ArchiveWriter();
  ArchiveWriter(const ArchiveWriter&) = delete;
  ArchiveWriter& operator=(const ArchiveWriter&) = delete;

  // Recording calls: thread-safe, they queue and return.
  void runStarted(const std::string& id, const nlohmann::json& describe);
  void commandChanged(const std::string& id, const nlohmann::json& command);
  void stateChanged(const std::string& id, const nlohmann::json& transition);
  // False when the chunk is dropped: the queue is full or the run's archive has failed.
  bool appendSamples(const std::string& id, std::vector<sim::Sample>&& chunk);
  // A written chunk's buffer, emptied, for the next chunk (RunArchive::spareChunk).
  std::vector<sim::Sample> spareChunk();
  // Never dropped while the run records: a replay needs every applied u (80 bytes an
  // instant, so a run's whole log is a few MB at most).
  void appendControls(const std::string& id, std::vector<engine::AppliedControl>&& chunk);
  void runEnded(const std::string& id, const nlohmann::json& describe);
  // Studies: queued in the same batches as runs.
  void studySaved(const engine::StudyRecord& study);
  void studyRowsAdded(const std::string& id, std::vector<engine::StudyRow>&& rows);
  void studyRemoved(const std::string& id);
  // Stops recording the run and queues its deletion.
  void remove(const std::string& id);
  // Blocks until every record queued before the call is written (or failed).
  void flush();

  // This process's status of a run it records; nullopt for other runs.
  std::optional<RecordingStatus> recording(const std::string& id) const;
  // Runs whose deletion is queued but not written: readers must not see them any more.
  bool removalPending(const std::string& id) const;
  std::set<std::string> pendingRemovals() const;
  Counters counters() const;
  engine::LatenessHistogram writeLatency() const;

 private:
  enum class Kind { kStart, kCommand, kState, kSamples, kControls, kEnd, kRemove, kStudy, kStudyRows, kStudyRemove };
  struct Record {
    Kind kind;
    std::string id;
    nlohmann::json json;
    std::vector<sim::Sample> samples;
    std::vector<engine::AppliedControl> controls{};
    engine::StudyRecord study{};
    std::vector<engine::StudyRow> rows{};
  };

  void enqueue(Record record);
  void writerLoop();
  void writeBatch(const std::deque<Record>& batch);
  void apply(const Record& record);
  void failBatch(const std::deque<Record>& batch, const std::string& message);
  void enforceRetentionWhenDue();

  const ArchiveOptions options_;
  std::unique_ptr<RunStore> store_;  // writer thread only
  std::unique_ptr<StudyStore> studies_;  // on store_'s connection; writer thread only

  mutable std::mutex mutex_;  // guards everything below, up to the writer thread's own state
  std::condition_variable wake_writer_;
  std::condition_variable written_;
  std::deque<Record> queue_;
  // Buffers of written chunks, kept for reuse (at most kSpareChunks).
  static constexpr std::size_t kSpareChunks = 256;
  std::vector<std::vector<sim::Sample>> spare_chunks_;
  std::size_t queued_samples_ = 0;
  std::uint64_t enqueued_ = 0;  // records ever queued
  std::uint64_t done_ = 0;      // records written or failed
  bool stopping_ = false;
  std::uint64_t flush_requested_ = 0;  // records to write without waiting for the interval
  std::map<std::string, RecordingStatus> recording_;  // runs recorded by this process
  std::set<std::string> removal_pending_;
  Counters counters_;
  engine::LatenessHistogram write_latency_;

  // The writer thread's own state.
  std::set<std::string> known_;  // runs present in the database
  std::chrono::steady_clock::time_point retention_checked_{};
  std::thread thread_;
};

}  // namespace amsim::archive
