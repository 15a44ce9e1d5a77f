// Wakes of event loops held back while a thread works through a burst, and delivered once
// per loop when the burst ends. A simulation worker that advances the real-time sessions
// due at one tick pushes a frame to a client of each (a control request, telemetry); each
// push would wake that client's I/O thread, which would then sleep again before the next
// push wakes it: a context switch per session per tick, the largest CPU cost of a
// real-time session on a virtual machine. Inside a WakeBatch the loops are woken once, at
// its end, with every frame of the burst queued (one wake per I/O thread per tick).
//
// Header-only and allocation-free: a thread_local pointer to the innermost batch, a fixed
// table of the loops held (a wake beyond it is delivered at once).
#pragma once

#include <array>
#include <cstddef>

namespace amsim::sys {

class WakeBatch {
 public:
  using Deliver = void (*)(void* loop);

  WakeBatch() : outer_(current_) { current_ = this; }
  ~WakeBatch() { release(); }
  WakeBatch(const WakeBatch&) = delete;
  WakeBatch& operator=(const WakeBatch&) = delete;

  // Called on the waking thread by a loop's wake path instead of waking it: true when the
  // wake is held (`deliver(loop)` runs once when the batch ends), false when no batch is
  // open on this thread or its table is full (the caller wakes the loop now).
  static bool hold(void* loop, Deliver deliver) {
    WakeBatch* batch = current_;
    if (batch == nullptr) return false;
    for (std::size_t i = 0; i < batch->count_; ++i)
      if (batch->held_[i].loop == loop) return true;
    if (batch->count_ == batch->held_.size()) return false;
    batch->held_[batch->count_++] = {loop, deliver};
    return true;
  }

  // Whether a batch is open on this thread.
  static bool open() { return current_ != nullptr; }

  // Delivers the held wakes now and closes the batch (the destructor then does nothing).
  void release() {
    if (released_) return;
    released_ = true;
    current_ = outer_;
    for (std::size_t i = 0; i < count_; ++i) held_[i].deliver(held_[i].loop);
    count_ = 0;
  }

 private:
  struct Held {
    void* loop;
    Deliver deliver;
  };
  static constexpr std::size_t kMaxLoops = 16;  // more than a server has I/O threads

  inline static thread_local WakeBatch* current_ = nullptr;
  WakeBatch* outer_;
  std::array<Held, kMaxLoops> held_{};
  std::size_t count_ = 0;
  bool released_ = false;
};

}  // namespace amsim::sys
