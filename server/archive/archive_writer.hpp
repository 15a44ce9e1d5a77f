// The recording side of the archive: a bounded in-memory queue that recording calls fill
// and return from (the simulation never waits on the disk, nor on a lock the writer
// holds: the hand-over is a lock-free push), and one writer thread that takes everything
// queued every batch_interval and writes it in one transaction. When a transaction fails,
// the runs in it are marked failed with the error and their later samples are not
// written, so no half-recorded run looks whole. When the database is locked by another
// process, the batch waits and is tried again (chunks beyond the bound become gaps).
#pragma once

#include "server/archive/archive_options.hpp"
#include "server/archive/run_store.hpp"
#include "server/archive/run_views.hpp"
#include "server/archive/study_store.hpp"
#include "server/engine/lateness_histogram.hpp"
#include "sim/sample.hpp"

#include <nlohmann/json.hpp>

#include <atomic>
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
    std::uint64_t samples_written = 0, samples_dropped = 0, samples_backfilled = 0, batches = 0, errors = 0,
                  retention_deleted = 0;
    std::size_t runs_tracked = 0;  // runs with an entry in memory (recording, not yet ended and written)
    std::string last_error;
    std::string blocked;  // why the writer is waiting to write (e.g. the database is locked); "" otherwise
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

  // Recording calls: thread-safe, lock-free (a push onto the writer's inbox), they queue
  // and return; a simulation worker never waits for the writer thread.
  void runStarted(const std::string& id, const nlohmann::json& describe);
  void commandChanged(const std::string& id, const nlohmann::json& command);
  void stateChanged(const std::string& id, const nlohmann::json& transition);
  // False when the chunk is refused: the queue holds max_queue_samples already. The caller
  // keeps the chunk (and reports it as a gap if it gives up on it).
  bool appendSamples(const std::string& id, std::vector<sim::Sample>&& chunk);
  void sampleGap(const std::string& id, const engine::SampleGap& gap);
  // A written chunk's buffer, emptied, for the next chunk (RunArchive::spareChunk); none
  // when the writer holds the spares at that moment (the caller never waits for it).
  std::vector<sim::Sample> spareChunk();
  // Never dropped while the run records: a replay needs every applied u (80 bytes an
  // instant, so a run's whole log is a few MB at most).
  void appendControls(const std::string& id, std::vector<engine::AppliedControl>&& chunk);
  void runEnded(const std::string& id, const nlohmann::json& describe);
  // Backfill (RunArchive::fillGap, refuseGap): queued past the sample bound.
  void fillGap(const std::string& id, const engine::SampleGap& gap, std::vector<sim::Sample>&& samples);
  void refuseGap(const std::string& id, const engine::SampleGap& gap, const std::string& reason);
  // Studies: queued in the same batches as runs.
  void studySaved(const engine::StudyRecord& study);
  void studyRowsAdded(const std::string& id, std::vector<engine::StudyRow>&& rows);
  void studyRemoved(const std::string& id);
  // Stops recording the run and queues its deletion.
  void remove(const std::string& id);
  // Blocks until every record queued before the call is written (or failed).
  void flush();

  // This process's status of a run it records (until its end is committed); nullopt
  // for other runs, whose row says it all.
  std::optional<RecordingStatus> recording(const std::string& id) const;
  // Runs whose deletion is queued but not written: readers must not see them any more.
  bool removalPending(const std::string& id) const;
  std::set<std::string> pendingRemovals() const;
  Counters counters() const;
  engine::LatenessHistogram writeLatency() const;

 private:
  enum class Kind {
    kStart, kCommand, kState, kSamples, kGap, kControls, kEnd, kFill, kRefuse, kRemove, kStudy, kStudyRows,
    kStudyRemove
  };
  struct Record {
    Kind kind;
    std::string id;
    nlohmann::json json;
    std::vector<sim::Sample> samples;
    std::vector<engine::AppliedControl> controls{};
    engine::StudyRecord study{};
    std::vector<engine::StudyRow> rows{};
    engine::SampleGap gap{};
    bool bounded = false;  // its samples count against max_queue_samples
  };
  // The inbox: a lock-free stack (producers push with compare-and-swap; the writer takes
  // it all with one exchange and reverses it into arrival order).
  struct Node {
    Record record;
    Node* next = nullptr;
  };

  void enqueue(Record record);
  std::deque<Record> takeInbox();
  void writerLoop();
  // True when the batch is done (written or failed); false when the database is locked
  // by another process and the batch must be tried again.
  bool writeBatch(const std::deque<Record>& batch);
  bool apply(const Record& record);  // false when the record was not written (its run is gone or failed)
  void failBatch(const std::deque<Record>& batch, const std::string& message);
  void enforceRetentionWhenDue();

  const ArchiveOptions options_;
  std::unique_ptr<RunStore> store_;  // writer thread only
  std::unique_ptr<StudyStore> studies_;  // on store_'s connection; writer thread only

  // Touched by producers: atomics only.
  std::atomic<Node*> inbox_{nullptr};
  std::atomic<std::size_t> queued_samples_{0};  // bounded samples queued, not yet written
  std::atomic<std::size_t> queued_records_{0};
  std::atomic<std::uint64_t> enqueued_{0};      // records ever queued
  std::atomic<std::uint64_t> refused_samples_{0};

  // Buffers of written chunks, kept for reuse (at most kSpareChunks); producers only
  // try_lock it.
  static constexpr std::size_t kSpareChunks = 256;
  std::mutex spare_mutex_;
  std::vector<std::vector<sim::Sample>> spare_chunks_;

  // Flush requests and the writer's progress (never taken by a producer).
  mutable std::mutex progress_mutex_;
  std::condition_variable wake_writer_;
  std::condition_variable written_;
  std::uint64_t done_ = 0;             // records written or failed
  std::uint64_t flush_requested_ = 0;  // records to write without waiting for the interval
  bool stopping_ = false;

  // What readers ask about (HTTP threads, the writer after each batch; a worker only in
  // runStarted and when it describes a run).
  mutable std::mutex status_mutex_;
  std::map<std::string, RecordingStatus> recording_;  // runs recorded by this process, until their end is written
  std::set<std::string> removal_pending_;
  Counters counters_;
  engine::LatenessHistogram write_latency_;

  // The writer thread's own state.
  std::set<std::string> known_;    // runs being recorded whose start is in the database and end is not
  std::map<std::string, std::string> failed_;  // runs being recorded whose writes failed, and why
  std::deque<Record> retry_;       // a batch the locked database refused, tried again first
  // A live run's row (samples_stored, t, steps) is updated at most every kPositionInterval
  // and at its end, not at every chunk: an UPDATE rewrites the whole row.
  static constexpr std::chrono::seconds kPositionInterval{2};
  struct Position {
    std::uint64_t samples = 0;  // stored since the row was last updated
    double t = 0.0;
    std::uint64_t steps = 0;
    int coordinates = kDof;  // of the run's samples
    std::chrono::steady_clock::time_point written{};
  };
  std::map<std::string, Position> positions_;  // runs in known_
  void writePosition(const std::string& id, Position& p);
  std::chrono::steady_clock::time_point retention_checked_{};
  std::thread thread_;
};

}  // namespace amsim::archive
