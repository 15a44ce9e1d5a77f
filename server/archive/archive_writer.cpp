#include "server/archive/archive_writer.hpp"

#include "server/archive/retention.hpp"
#include "server/log/log.hpp"
#include "server/sys/thread_name.hpp"
#include "server/sys/thread_priority.hpp"

#include <SQLiteCpp/Exception.h>
#include <SQLiteCpp/Transaction.h>
#include <sqlite3.h>

#include <algorithm>

namespace amsim::archive {

using nlohmann::json;

ArchiveWriter::ArchiveWriter(const ArchiveOptions& options, std::unique_ptr<RunStore> store)
    : options_(options), store_(std::move(store)) {
  if (store_) studies_ = std::make_unique<StudyStore>(store_->database());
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
  if (thread_.joinable()) {
    {
      std::lock_guard lock(progress_mutex_);
      stopping_ = true;
    }
    wake_writer_.notify_all();
    thread_.join();
  }
  for (Node* n = inbox_.exchange(nullptr); n;) {  // without a store: records never written
    Node* next = n->next;
    delete n;
    n = next;
  }
}

// ---- recording ------------------------------------------------------------------------

void ArchiveWriter::enqueue(Record record) {
  // Counted before it is pushed, so that flush() waits for every record pushed before it
  // (and perhaps for a few pushed while it started), never for fewer.
  enqueued_.fetch_add(1, std::memory_order_acq_rel);
  queued_records_.fetch_add(1, std::memory_order_relaxed);
  Node* node = new Node{std::move(record), inbox_.load(std::memory_order_relaxed)};
  while (!inbox_.compare_exchange_weak(node->next, node, std::memory_order_release, std::memory_order_relaxed)) {
  }
  // No notification: the writer takes the inbox every batch_interval (flush() wakes it).
}

void ArchiveWriter::runStarted(const std::string& id, const json& describe) {
  {
    std::lock_guard lock(status_mutex_);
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
  Record record{Kind::kControls, id, nullptr, {}};
  record.controls = std::move(chunk);
  enqueue(std::move(record));
}

bool ArchiveWriter::appendSamples(const std::string& id, std::vector<sim::Sample>&& chunk) {
  const std::size_t n = chunk.size();
  // A bounded queue: the simulation never waits for the disk; a chunk beyond the bound is
  // refused and stays with the caller.
  std::size_t queued = queued_samples_.load(std::memory_order_relaxed);
  do {
    if (queued + n > options_.max_queue_samples) return false;
  } while (!queued_samples_.compare_exchange_weak(queued, queued + n, std::memory_order_relaxed));
  Record record{Kind::kSamples, id, nullptr, std::move(chunk)};
  record.bounded = true;
  enqueue(std::move(record));
  return true;
}

void ArchiveWriter::sampleGap(const std::string& id, const engine::SampleGap& gap) {
  Record record{Kind::kGap, id, nullptr, {}};
  record.gap = gap;
  enqueue(std::move(record));
}

std::vector<sim::Sample> ArchiveWriter::spareChunk() {
  std::unique_lock lock(spare_mutex_, std::try_to_lock);
  if (!lock || spare_chunks_.empty()) return {};
  std::vector<sim::Sample> chunk = std::move(spare_chunks_.back());
  spare_chunks_.pop_back();
  return chunk;
}

void ArchiveWriter::runEnded(const std::string& id, const json& describe) {
  enqueue({Kind::kEnd, id, describe, {}});
}

void ArchiveWriter::fillGap(const std::string& id, const engine::SampleGap& gap, std::vector<sim::Sample>&& samples) {
  Record record{Kind::kFill, id, nullptr, std::move(samples)};
  record.gap = gap;
  enqueue(std::move(record));
}

void ArchiveWriter::refuseGap(const std::string& id, const engine::SampleGap& gap, const std::string& reason) {
  Record record{Kind::kRefuse, id, reason, {}};
  record.gap = gap;
  enqueue(std::move(record));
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
    std::lock_guard lock(status_mutex_);
    removal_pending_.insert(id);
  }
  enqueue({Kind::kStudyRemove, id, nullptr, {}});
}

void ArchiveWriter::remove(const std::string& id) {
  {
    std::lock_guard lock(status_mutex_);
    removal_pending_.insert(id);
    recording_.erase(id);
  }
  enqueue({Kind::kRemove, id, nullptr, {}});
}

void ArchiveWriter::flush() {
  const std::uint64_t target = enqueued_.load(std::memory_order_acquire);
  std::unique_lock lock(progress_mutex_);
  flush_requested_ = std::max(flush_requested_, target);
  wake_writer_.notify_one();
  written_.wait(lock, [&] { return done_ >= target || !thread_.joinable(); });
}

// ---- the writer thread ----------------------------------------------------------------

std::deque<ArchiveWriter::Record> ArchiveWriter::takeInbox() {
  Node* n = inbox_.exchange(nullptr, std::memory_order_acquire);
  // The stack holds the newest first.
  Node* reversed = nullptr;
  while (n) {
    Node* next = n->next;
    n->next = reversed;
    reversed = n;
    n = next;
  }
  std::deque<Record> out;
  while (reversed) {
    Node* next = reversed->next;
    out.push_back(std::move(reversed->record));
    delete reversed;
    reversed = next;
  }
  return out;
}

void ArchiveWriter::writerLoop() {
  bool locked = false;
  std::chrono::steady_clock::time_point locked_since{};
  for (;;) {
    bool stopping = false;
    {
      std::unique_lock lock(progress_mutex_);
      // Batch for a while: one transaction per interval, not per record.
      wake_writer_.wait_for(lock, options_.batch_interval, [&] { return stopping_ || flush_requested_ > done_; });
      stopping = stopping_;
    }
    std::deque<Record> batch = std::move(retry_);
    retry_.clear();
    for (auto& r : takeInbox()) batch.push_back(std::move(r));
    if (batch.empty()) {
      if (stopping) break;
      continue;
    }
    if (!writeBatch(batch)) {
      // Locked by another process: nothing was written; the batch waits (new sample
      // chunks meet the bound meanwhile and become gaps), up to a limit.
      const auto now = std::chrono::steady_clock::now();
      if (!locked) {
        locked = true;
        locked_since = now;
      }
      if (now - locked_since < options_.locked_retry_limit) {
        retry_ = std::move(batch);
        continue;
      }
      failBatch(batch, "the database is locked by another process (waited " +
                           std::to_string(options_.locked_retry_limit.count() / 1000) + " s)");
    }
    if (locked) {
      log::info("archive_database_unlocked",
                {{"dir", options_.dir.string()},
                 {"waited_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - locked_since).count()}});
      locked = false;
      std::lock_guard lock(status_mutex_);
      counters_.blocked.clear();
    }
    std::size_t bounded = 0;
    for (const auto& r : batch)
      if (r.bounded) bounded += r.samples.size();
    queued_samples_.fetch_sub(bounded, std::memory_order_relaxed);
    queued_records_.fetch_sub(batch.size(), std::memory_order_relaxed);
    {
      std::lock_guard lock(spare_mutex_);
      for (auto& r : batch) {
        if (r.kind != Kind::kSamples || r.samples.capacity() == 0 || spare_chunks_.size() >= kSpareChunks) continue;
        r.samples.clear();
        spare_chunks_.push_back(std::move(r.samples));
      }
    }
    {
      std::lock_guard lock(progress_mutex_);
      done_ += batch.size();
    }
    written_.notify_all();
    batch.clear();
    if (options_.max_bytes > 0) enforceRetentionWhenDue();
  }
}

bool ArchiveWriter::writeBatch(const std::deque<Record>& batch) {
  const auto start = std::chrono::steady_clock::now();
  const std::set<std::string> known_before = known_;
  const std::map<std::string, std::string> failed_before = failed_;
  const std::map<std::string, Position> positions_before = positions_;
  std::vector<char> written(batch.size(), 0);
  try {
    SQLite::Transaction tx(store_->database());
    for (std::size_t i = 0; i < batch.size(); ++i) written[i] = apply(batch[i]) ? 1 : 0;
    for (auto& [id, p] : positions_)
      if (p.samples > 0 && start - p.written >= kPositionInterval) writePosition(id, p);
    tx.commit();
  } catch (const SQLite::Exception& e) {
    known_ = known_before;  // the transaction rolled back
    failed_ = failed_before;
    positions_ = positions_before;
    const int code = e.getErrorCode() & 0xff;
    if (code == SQLITE_BUSY || code == SQLITE_LOCKED) {
      std::lock_guard lock(status_mutex_);
      if (counters_.blocked.empty()) {
        log::error("archive_database_locked", {{"dir", options_.dir.string()},
                                               {"error", e.what()},
                                               {"action", "writes wait and are tried again"}});
        ++counters_.errors;
        counters_.blocked = std::string("the database is locked by another process: ") + e.what();
        counters_.last_error = "archive write waiting: " + counters_.blocked;
      }
      return false;
    }
    failBatch(batch, e.what());
    return true;
  } catch (const std::exception& e) {
    known_ = known_before;
    failed_ = failed_before;
    positions_ = positions_before;
    failBatch(batch, e.what());
    return true;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::lock_guard lock(status_mutex_);
  write_latency_.add(seconds);
  ++counters_.batches;
  for (std::size_t i = 0; i < batch.size(); ++i) {
    const Record& r = batch[i];
    if (r.kind == Kind::kRemove || r.kind == Kind::kStudyRemove) {
      removal_pending_.erase(r.id);
      continue;
    }
    auto it = recording_.find(r.id);
    switch (r.kind) {
      case Kind::kSamples:
        if (written[i]) {
          counters_.samples_written += r.samples.size();
          if (it != recording_.end()) it->second.stored += r.samples.size();
        } else {  // a failed run's
          counters_.samples_dropped += r.samples.size();
          if (it != recording_.end()) it->second.dropped += r.samples.size();
        }
        break;
      case Kind::kGap:
        counters_.samples_dropped += r.gap.samples;
        if (it != recording_.end()) {
          it->second.dropped += r.gap.samples;
          if (written[i]) it->second.gaps.push_back(r.gap);
        }
        break;
      case Kind::kFill:
        if (written[i]) {
          counters_.samples_written += r.samples.size();
          counters_.samples_backfilled += r.samples.size();
        }
        break;
      case Kind::kEnd:
        // The row says it all now; a run whose start never reached the database keeps its
        // entry (and error), since nothing else knows of it.
        if (it != recording_.end() && written[i]) recording_.erase(it);
        break;
      default:
        break;
    }
  }
  return true;
}

void ArchiveWriter::failBatch(const std::deque<Record>& batch, const std::string& message) {
  log::error("archive_write_failed", {{"dir", options_.dir.string()}, {"records", batch.size()}, {"error", message}});
  const std::string error = "archive write failed: " + message;
  std::lock_guard lock(status_mutex_);
  ++counters_.errors;
  counters_.last_error = error;
  for (const auto& r : batch) {
    if (r.kind == Kind::kSamples) counters_.samples_dropped += r.samples.size();
    auto it = recording_.find(r.id);
    if (it == recording_.end()) continue;
    // Its later samples are not written: no half-recorded run looks whole. Its end is,
    // with the error, when writes succeed again.
    if (known_.count(r.id)) failed_.emplace(r.id, error);
    if (it->second.error.empty()) it->second.error = error;
    if (r.kind == Kind::kSamples) it->second.dropped += r.samples.size();
    if (r.kind == Kind::kGap) it->second.dropped += r.gap.samples;
  }
}

bool ArchiveWriter::apply(const Record& r) {
  switch (r.kind) {  // studies: no recording status, no sample queue
    case Kind::kStudy:
      studies_->save(r.study);
      return true;
    case Kind::kStudyRows:
      for (const auto& row : r.rows) studies_->addRow(r.id, row);
      return true;
    case Kind::kStudyRemove:
      studies_->remove(r.id);
      return true;
    case Kind::kFill:  // an ended run's: its row decides
      return store_->fillGap(r.id, r.gap, r.samples);
    case Kind::kRefuse:
      store_->refuseGap(r.id, r.gap, r.json.is_string() ? r.json.get<std::string>() : std::string());
      return true;
    case Kind::kStart:
      store_->insertRun(r.id, r.json);
      known_.insert(r.id);
      return true;
    case Kind::kRemove:
      store_->deleteRun(r.id);
      known_.erase(r.id);
      failed_.erase(r.id);
      positions_.erase(r.id);
      return true;
    default:
      break;
  }
  if (!known_.count(r.id)) return false;  // deleted while live, or its start failed
  if (auto f = failed_.find(r.id); f != failed_.end()) {
    // Records of a run whose earlier writes failed are not written, but for its end: the
    // row then keeps the final description and the error ("failed").
    if (r.kind != Kind::kEnd) return false;
    if (auto p = positions_.find(r.id); p != positions_.end()) {
      writePosition(r.id, p->second);
      positions_.erase(p);
    }
    store_->endRun(r.id, r.json);
    store_->setArchiveError(r.id, f->second);
    known_.erase(r.id);
    failed_.erase(f);
    return true;
  }
  switch (r.kind) {
    case Kind::kCommand:
      store_->putCommand(r.id, r.json);
      break;
    case Kind::kState:
      store_->addTransition(r.id, r.json);
      break;
    case Kind::kSamples: {
      if (r.samples.empty()) break;
      store_->addSampleChunk(r.id, r.samples);
      Position& p = positions_[r.id];
      p.samples += r.samples.size();
      p.t = r.samples.back().t;
      p.steps = r.samples.back().step;
      p.coordinates = static_cast<int>(r.samples.back().xi.size());
      break;
    }
    case Kind::kGap:
      store_->addGap(r.id, r.gap);
      break;
    case Kind::kControls:
      store_->addControlChunk(r.id, r.controls);
      break;
    case Kind::kEnd:
      if (auto p = positions_.find(r.id); p != positions_.end()) {
        writePosition(r.id, p->second);
        positions_.erase(p);
      }
      store_->endRun(r.id, r.json);
      known_.erase(r.id);  // nothing more of it comes but backfills, which the row decides
      break;
    default:
      break;
  }
  return true;
}

void ArchiveWriter::writePosition(const std::string& id, Position& p) {
  if (p.samples > 0) store_->addPosition(id, p.samples, p.t, p.steps, p.coordinates);
  p.samples = 0;
  p.written = std::chrono::steady_clock::now();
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
  std::lock_guard lock(status_mutex_);
  if (!failure) {
    counters_.retention_deleted += deleted.size();
    return;
  }
  ++counters_.errors;
  counters_.last_error = "archive retention failed: " + *failure;
}

// ---- what readers ask of it -----------------------------------------------------------

std::optional<RecordingStatus> ArchiveWriter::recording(const std::string& id) const {
  std::lock_guard lock(status_mutex_);
  auto it = recording_.find(id);
  if (it == recording_.end()) return std::nullopt;
  return it->second;
}

bool ArchiveWriter::removalPending(const std::string& id) const {
  std::lock_guard lock(status_mutex_);
  return removal_pending_.count(id) > 0;
}

std::set<std::string> ArchiveWriter::pendingRemovals() const {
  std::lock_guard lock(status_mutex_);
  return removal_pending_;
}

ArchiveWriter::Counters ArchiveWriter::counters() const {
  std::lock_guard lock(status_mutex_);
  Counters c = counters_;
  c.queue_records = queued_records_.load(std::memory_order_relaxed);
  c.queue_samples = queued_samples_.load(std::memory_order_relaxed);
  c.runs_tracked = recording_.size();
  return c;
}

engine::LatenessHistogram ArchiveWriter::writeLatency() const {
  std::lock_guard lock(status_mutex_);
  return write_latency_;
}

}  // namespace amsim::archive
