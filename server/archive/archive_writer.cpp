#include "server/archive/archive_writer.hpp"

#include "server/archive/retention.hpp"
#include "server/log/log.hpp"
#include "server/sys/thread_name.hpp"
#include "server/sys/thread_priority.hpp"

#include <SQLiteCpp/Transaction.h>

#include <algorithm>

namespace amsim::archive {

using nlohmann::json;

ArchiveWriter::ArchiveWriter(const ArchiveOptions& options, std::unique_ptr<RunStore> store)
    : options_(options), store_(std::move(store)) {
  if (store_) {
    known_ = store_->runIds();
    studies_ = std::make_unique<StudyStore>(store_->database());
  }
}

void ArchiveWriter::start() {
  if (!store_ || thread_.joinable()) return;
  thread_ = std::thread([this] {
    sys::nameCurrentThread("amsim-archive");
    sys::lowerCurrentThreadPriority();  // gives way to the simulation workers
    writerLoop();
  });
}

ArchiveWriter::~ArchiveWriter() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_writer_.notify_all();
  thread_.join();
}

// ---- recording ------------------------------------------------------------------------

void ArchiveWriter::enqueue(Record record) {
  {
    std::lock_guard lock(mutex_);
    queued_samples_ += record.samples.size();
    queue_.push_back(std::move(record));
    ++enqueued_;
  }
  wake_writer_.notify_one();
}

void ArchiveWriter::runStarted(const std::string& id, const json& describe) {
  {
    std::lock_guard lock(mutex_);
    recording_[id] = RecordingStatus{};
  }
  enqueue({Kind::kStart, id, describe, {}});
}

void ArchiveWriter::commandChanged(const std::string& id, const json& command) {
  enqueue({Kind::kCommand, id, command, {}});
}

void ArchiveWriter::stateChanged(const std::string& id, const json& transition) {
  enqueue({Kind::kState, id, transition, {}});
}

void ArchiveWriter::appendControls(const std::string& id, std::vector<engine::AppliedControl>&& chunk) {
  {
    std::lock_guard lock(mutex_);
    Record record{Kind::kControls, id, nullptr, {}};
    record.controls = std::move(chunk);
    queue_.push_back(std::move(record));
    ++enqueued_;
  }
  wake_writer_.notify_one();
}

bool ArchiveWriter::appendSamples(const std::string& id, std::vector<sim::Sample>&& chunk) {
  const std::size_t n = chunk.size();
  {
    std::lock_guard lock(mutex_);
    auto& run = recording_[id];
    // A bounded queue: the simulation never waits for the disk, and a disk that cannot
    // keep up costs this run these samples (counted, shown in its archive status).
    if (!run.error.empty() || queued_samples_ + n > options_.max_queue_samples) {
      run.dropped += n;
      counters_.samples_dropped += n;
      return false;
    }
    queued_samples_ += n;
    queue_.push_back({Kind::kSamples, id, nullptr, std::move(chunk)});
    ++enqueued_;
  }
  wake_writer_.notify_one();
  return true;
}

std::vector<sim::Sample> ArchiveWriter::spareChunk() {
  std::lock_guard lock(mutex_);
  if (spare_chunks_.empty()) return {};
  std::vector<sim::Sample> chunk = std::move(spare_chunks_.back());
  spare_chunks_.pop_back();
  return chunk;
}

void ArchiveWriter::runEnded(const std::string& id, const json& describe) {
  enqueue({Kind::kEnd, id, describe, {}});
}

void ArchiveWriter::studySaved(const engine::StudyRecord& study) {
  Record r{Kind::kStudy, study.id, nullptr, {}};
  r.study = study;
  enqueue(std::move(r));
}

void ArchiveWriter::studyRowsAdded(const std::string& id, std::vector<engine::StudyRow>&& rows) {
  Record r{Kind::kStudyRows, id, nullptr, {}};
  r.rows = std::move(rows);
  enqueue(std::move(r));
}

void ArchiveWriter::studyRemoved(const std::string& id) {
  {
    std::lock_guard lock(mutex_);
    removal_pending_.insert(id);
  }
  enqueue({Kind::kStudyRemove, id, nullptr, {}});
}

void ArchiveWriter::remove(const std::string& id) {
  {
    std::lock_guard lock(mutex_);
    removal_pending_.insert(id);
    recording_.erase(id);
  }
  enqueue({Kind::kRemove, id, nullptr, {}});
}

void ArchiveWriter::flush() {
  std::unique_lock lock(mutex_);
  const std::uint64_t target = enqueued_;
  flush_requested_ = std::max(flush_requested_, target);
  wake_writer_.notify_one();
  written_.wait(lock, [&] { return done_ >= target || !thread_.joinable(); });
}

// ---- the writer thread ----------------------------------------------------------------

void ArchiveWriter::writerLoop() {
  std::deque<Record> batch;
  for (;;) {
    {
      std::unique_lock lock(mutex_);
      // Batch for a while: one transaction per interval, not per record.
      wake_writer_.wait_for(lock, options_.batch_interval,
                            [&] { return stopping_ || flush_requested_ > done_; });
      if (queue_.empty()) {
        if (stopping_) break;
        continue;
      }
      batch.swap(queue_);
      std::size_t n = 0;
      for (const auto& r : batch) n += r.samples.size();
      queued_samples_ -= n;
    }
    writeBatch(batch);
    {
      std::lock_guard lock(mutex_);
      done_ += batch.size();
      for (auto& r : batch) {
        if (r.samples.capacity() == 0 || spare_chunks_.size() >= kSpareChunks) continue;
        r.samples.clear();
        spare_chunks_.push_back(std::move(r.samples));
      }
    }
    batch.clear();
    written_.notify_all();
    if (options_.max_bytes > 0) enforceRetentionWhenDue();
  }
}

void ArchiveWriter::writeBatch(const std::deque<Record>& batch) {
  const auto start = std::chrono::steady_clock::now();
  const std::set<std::string> known_before = known_;
  try {
    SQLite::Transaction tx(store_->database());
    for (const auto& r : batch) apply(r);
    tx.commit();
  } catch (const std::exception& e) {
    known_ = known_before;  // the transaction rolled back
    failBatch(batch, e.what());
    return;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::lock_guard lock(mutex_);
  write_latency_.add(seconds);
  ++counters_.batches;
  for (const auto& r : batch) {
    auto it = recording_.find(r.id);
    if (r.kind == Kind::kEnd && it != recording_.end() && it->second.error.empty()) it->second.end_written = true;
    if (r.kind != Kind::kSamples) continue;
    counters_.samples_written += r.samples.size();
    if (it != recording_.end()) it->second.stored += r.samples.size();
  }
  for (const auto& r : batch)
    if (r.kind == Kind::kRemove || r.kind == Kind::kStudyRemove) removal_pending_.erase(r.id);
}

void ArchiveWriter::failBatch(const std::deque<Record>& batch, const std::string& message) {
  log::error("archive_write_failed", {{"dir", options_.dir.string()}, {"records", batch.size()}, {"error", message}});
  std::lock_guard lock(mutex_);
  ++counters_.errors;
  counters_.last_error = "archive write failed: " + message;
  for (const auto& r : batch) {
    auto it = recording_.find(r.id);
    if (it == recording_.end()) continue;
    if (it->second.error.empty()) it->second.error = counters_.last_error;
    it->second.dropped += r.samples.size();
    counters_.samples_dropped += r.samples.size();
  }
}

void ArchiveWriter::apply(const Record& r) {
  switch (r.kind) {  // studies: no recording status, no sample queue
    case Kind::kStudy:
      studies_->save(r.study);
      return;
    case Kind::kStudyRows:
      for (const auto& row : r.rows) studies_->addRow(r.id, row);
      return;
    case Kind::kStudyRemove:
      studies_->remove(r.id);
      return;
    default:
      break;
  }
  if (r.kind != Kind::kStart && r.kind != Kind::kRemove && !known_.count(r.id)) return;
  {
    // Records of a run whose earlier writes failed are dropped: no half-recorded runs
    // appear as if they were whole.
    std::lock_guard lock(mutex_);
    if (auto it = recording_.find(r.id); it != recording_.end() && !it->second.error.empty() && r.kind != Kind::kRemove)
      return;
  }
  switch (r.kind) {
    case Kind::kStart:
      store_->insertRun(r.id, r.json);
      known_.insert(r.id);
      break;
    case Kind::kCommand:
      store_->putCommand(r.id, r.json);
      break;
    case Kind::kState:
      store_->addTransition(r.id, r.json);
      break;
    case Kind::kSamples:
      store_->addSampleChunk(r.id, r.samples);
      break;
    case Kind::kControls:
      store_->addControlChunk(r.id, r.controls);
      break;
    case Kind::kEnd:
      store_->endRun(r.id, r.json);
      break;
    case Kind::kRemove:
      store_->deleteRun(r.id);
      known_.erase(r.id);
      break;
    default:
      break;
  }
}

void ArchiveWriter::enforceRetentionWhenDue() {
  const auto now = std::chrono::steady_clock::now();
  if (now - retention_checked_ < options_.retention_interval) return;
  retention_checked_ = now;
  std::vector<std::string> deleted;
  std::optional<std::string> failure;
  try {
    deleteOldestEndedRuns(*store_, options_.max_bytes, deleted);
  } catch (const std::exception& e) {
    failure = e.what();
  }
  for (const auto& id : deleted) known_.erase(id);
  std::lock_guard lock(mutex_);
  if (!failure) {
    counters_.retention_deleted += deleted.size();
    return;
  }
  ++counters_.errors;
  counters_.last_error = "archive retention failed: " + *failure;
}

// ---- what readers ask of it -----------------------------------------------------------

std::optional<RecordingStatus> ArchiveWriter::recording(const std::string& id) const {
  std::lock_guard lock(mutex_);
  auto it = recording_.find(id);
  if (it == recording_.end()) return std::nullopt;
  return it->second;
}

bool ArchiveWriter::removalPending(const std::string& id) const {
  std::lock_guard lock(mutex_);
  return removal_pending_.count(id) > 0;
}

std::set<std::string> ArchiveWriter::pendingRemovals() const {
  std::lock_guard lock(mutex_);
  return removal_pending_;
}

ArchiveWriter::Counters ArchiveWriter::counters() const {
  std::lock_guard lock(mutex_);
  Counters c = counters_;
  c.queue_records = queue_.size();
  c.queue_samples = queued_samples_;
  return c;
}

engine::LatenessHistogram ArchiveWriter::writeLatency() const {
  std::lock_guard lock(mutex_);
  return write_latency_;
}

}  // namespace amsim::archive
