#include "server/archive/reader_pool.hpp"

#include "server/archive/database.hpp"
#include "server/archive/run_store.hpp"
#include "server/archive/study_store.hpp"

#include <algorithm>
#include <utility>

namespace amsim::archive {

struct ReaderPool::Reader {
  explicit Reader(std::unique_ptr<SQLite::Database> db)
      : runs(std::make_unique<RunStore>(std::move(db))), studies(std::make_unique<StudyStore>(runs->database())) {}
  ~Reader() { studies.reset(); }  // its statements before the connection RunStore owns
  std::unique_ptr<RunStore> runs;
  std::unique_ptr<StudyStore> studies;  // on runs' connection
};

ReaderPool::ReaderPool(std::filesystem::path file, bool require_current_schema, std::size_t max_connections)
    : file_(std::move(file)),
      require_current_schema_(require_current_schema),
      max_connections_(std::max<std::size_t>(1, max_connections)) {
  idle_.push_back(open());
  opened_ = 1;
}

ReaderPool::~ReaderPool() = default;

std::unique_ptr<ReaderPool::Reader> ReaderPool::open() const {
  return std::make_unique<Reader>(openForReading(file_, require_current_schema_));
}

ReaderPool::Lease ReaderPool::acquire() const {
  std::unique_lock lock(mutex_);
  returned_.wait(lock, [&] { return !idle_.empty() || opened_ < max_connections_; });
  if (!idle_.empty()) {
    std::unique_ptr<Reader> reader = std::move(idle_.back());
    idle_.pop_back();
    ++lent_;
    return Lease(this, std::move(reader));
  }
  // Opened outside the lock: the other readers need not wait for a file to open.
  ++opened_;
  lock.unlock();
  std::unique_ptr<Reader> reader;
  try {
    reader = open();
  } catch (...) {
    lock.lock();
    --opened_;
    lock.unlock();
    returned_.notify_one();
    throw;
  }
  lock.lock();
  ++lent_;
  return Lease(this, std::move(reader));
}

void ReaderPool::giveBack(std::unique_ptr<Reader> reader) const {
  {
    std::lock_guard lock(mutex_);
    --lent_;
    idle_.push_back(std::move(reader));
  }
  returned_.notify_one();
}

std::size_t ReaderPool::opened() const {
  std::lock_guard lock(mutex_);
  return opened_;
}

std::size_t ReaderPool::lent() const {
  std::lock_guard lock(mutex_);
  return lent_;
}

ReaderPool::Lease::Lease(const ReaderPool* pool, std::unique_ptr<Reader> reader)
    : pool_(pool), reader_(std::move(reader)) {}

ReaderPool::Lease::Lease(Lease&& other) noexcept : pool_(other.pool_), reader_(std::move(other.reader_)) {}

ReaderPool::Lease::~Lease() {
  if (reader_) pool_->giveBack(std::move(reader_));
}

RunStore& ReaderPool::Lease::runs() { return *reader_->runs; }

StudyStore& ReaderPool::Lease::studies() { return *reader_->studies; }

}  // namespace amsim::archive
