// A bounded multi-producer, single-consumer queue of samples and events between simulation
// workers and the DDS writer thread. Slots are preallocated and reused (strings keep their
// capacity), so a steady stream of samples does not allocate; a full queue rejects the item.
#pragma once

#include "server/dds/dds_bridge.hpp"
#include "server/sys/wake_batch.hpp"

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

namespace amsim::dds {

struct QueuedItem {
  // Retire: an ended session's sample and request instances to dispose and unregister;
  // Forget: a dropped session's amsim/session and amsim/v2/vehicle instances to unregister
  // (after its items); Describe: a new session's vehicle sample to write (queued with its
  // first sample, never dropped).
  enum class Kind { Sample, Event, Retire, Forget, Describe } kind = Kind::Sample;
  DdsBridge::SessionRef session;  // whose item; its counts are updated when handled
  std::uint64_t seq = 0;          // Describe: the session's number of coordinates
  std::int64_t enqueued_ns = 0;  // wall clock (system_clock) when published: source timestamp
  sim::Sample sample;            // Kind::Sample
  SessionEventInfo event;        // Kind::Event (its session_id/seq are unused)
};

class SampleQueue {
 public:
  // `reserved` of the slots are kept for items pushed with `reserved = true` (the end of a
  // session), so that samples filling the queue cannot push them out.
  SampleQueue(std::size_t capacity, std::size_t reserved)
      : slots_(capacity + reserved), reserved_(reserved) {}

  // Fills the next free slot with `fill(slot)`; false when the queue is full or closed.
  template <class Fill>
  bool push(Fill&& fill, bool reserved = false) {
    bool was_empty = false;
    {
      std::lock_guard lock(mutex_);
      const std::size_t limit = reserved ? slots_.size() : slots_.size() - reserved_;
      if (closed_ || count_ >= limit) return false;
      fill(slots_[(head_ + count_) % slots_.size()]);
      was_empty = (count_ == 0);
      ++count_;
      ++pushed_;
    }
    // Only a consumer that found the queue empty can be asleep. A worker advancing a tick's
    // sessions wakes it once, when it is done with them (sys::WakeBatch).
    if (was_empty && !sys::WakeBatch::hold(this, &SampleQueue::wakeConsumer)) ready_.notify_one();
    return true;
  }

  // Moves up to out.size() items into `out` (by swapping, so capacities circulate), waiting
  // until at least one is there or the queue is closed; returns how many were taken.
  std::size_t popBatch(std::vector<QueuedItem>& out) {
    std::unique_lock lock(mutex_);
    ready_.wait(lock, [&] { return count_ > 0 || closed_; });
    std::size_t taken = 0;
    while (count_ > 0 && taken < out.size()) {
      std::swap(out[taken++], slots_[head_]);
      head_ = (head_ + 1) % slots_.size();
      --count_;
    }
    return taken;
  }

  // Consumer side: records that `n` popped items are fully handled (for waitHandled).
  void markHandled(std::size_t n) {
    {
      std::lock_guard lock(mutex_);
      handled_ += n;
    }
    handled_cv_.notify_all();
  }

  // Waits until every item pushed before the call has been handled.
  bool waitHandled(std::chrono::milliseconds timeout) {
    std::unique_lock lock(mutex_);
    const std::uint64_t target = pushed_;
    return handled_cv_.wait_for(lock, timeout, [&] { return handled_ >= target; });
  }

  // After close, push fails and popBatch returns what is left, then 0.
  void close() {
    {
      std::lock_guard lock(mutex_);
      closed_ = true;
    }
    ready_.notify_all();
  }

 private:
  static void wakeConsumer(void* queue) { static_cast<SampleQueue*>(queue)->ready_.notify_one(); }

  std::mutex mutex_;
  std::condition_variable ready_;
  std::condition_variable handled_cv_;
  std::vector<QueuedItem> slots_;
  const std::size_t reserved_;
  std::size_t head_ = 0;
  std::size_t count_ = 0;
  std::uint64_t pushed_ = 0;
  std::uint64_t handled_ = 0;
  bool closed_ = false;
};

}  // namespace amsim::dds
