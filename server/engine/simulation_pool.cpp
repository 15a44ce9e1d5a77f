#include "server/engine/simulation_pool.hpp"

#include "server/log/log.hpp"
#include "server/sys/realtime_scheduling.hpp"
#include "server/sys/thread_name.hpp"
#include "server/sys/wake_batch.hpp"

#include <optional>
#include <string>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace amsim::engine {

namespace {

// Until `when`, without giving the core away: the last microseconds before a due batch.
void watchTheClockUntil(Session::Clock::time_point when) {
  while (Session::Clock::now() < when) {
#if defined(__x86_64__) || defined(__i386__)
    _mm_pause();  // lets the sibling hyperthread run and saves power while spinning
#elif defined(__aarch64__)
    asm volatile("yield");
#endif
  }
}

// The calling worker's policy, switched only when it changes (a system call each time).
class WorkerPolicy {
 public:
  explicit WorkerPolicy(int fifo_priority) : priority_(fifo_priority) {}
  // For waiting and for due batches.
  void due() {
    if (priority_ <= 0 || fifo_) return;
    const std::string refused = sys::enterFifoScheduling(priority_);
    if (!refused.empty()) {
      // serve checked it before starting; a system that changes its mind is reported once.
      log::warn("realtime_scheduling_refused", {{"thread", "simulation worker"}, {"error", refused}});
      priority_ = 0;
      return;
    }
    fifo_ = true;
  }
  // For fast sessions and background slices.
  void notDue() {
    if (!fifo_) return;
    sys::leaveFifoScheduling();
    fifo_ = false;
  }

 private:
  int priority_;
  bool fifo_ = false;
};

}  // namespace

SimulationPool::SimulationPool(const PoolSettings& settings) : settings_(settings) {
  int n = settings.workers;
  if (n <= 0) n = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  worker_count_ = n;
  for (int i = 0; i < n; ++i) {
    threads_.emplace_back([this, i] {
      sys::nameCurrentThread("amsim-sim-" + std::to_string(i));
      workerLoop();
    });
  }
}

SimulationPool::~SimulationPool() { stop(); }

void SimulationPool::stop() {
  {
    std::lock_guard lock(mutex_);
    if (stopping_ && threads_.empty()) return;
    stopping_ = true;
  }
  wakeup_.notify_all();
  for (auto& t : threads_)
    if (t.joinable()) t.join();
  threads_.clear();
  std::lock_guard lock(mutex_);
  while (!realtime_.empty()) realtime_.pop();
  fast_.clear();
  background_.clear();
  scheduled_.clear();
}

void SimulationPool::enqueueLocked(const std::shared_ptr<Session>& session, Clock::time_point when) {
  const std::uint64_t ticket = order_++;
  scheduled_[session.get()].ticket = ticket;
  if (when == Clock::time_point::min()) fast_.push_back({session, ticket});
  else realtime_.push({when, ticket, session});
}

void SimulationPool::enqueueNowLocked(const std::shared_ptr<Session>& session) {
  enqueueLocked(session, session->mode() == RunMode::kFast ? Clock::time_point::min() : Clock::now());
}

void SimulationPool::schedule(const std::shared_ptr<Session>& session) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_ || !session->runnable()) return;
    if (scheduled_.count(session.get())) return;
    enqueueNowLocked(session);
  }
  wakeup_.notify_one();
}

void SimulationPool::wake(const std::shared_ptr<Session>& session) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_ || !session->runnable()) return;
    auto it = scheduled_.find(session.get());
    if (it != scheduled_.end() && it->second.running) {
      it->second.wake_pending = true;
      return;
    }
    enqueueNowLocked(session);  // a later entry (its timeout) becomes stale
  }
  wakeup_.notify_one();
}

void SimulationPool::submit(std::shared_ptr<BackgroundTask> task) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return;
    background_.push_back(std::move(task));
  }
  wakeup_.notify_one();
}

void SimulationPool::workerLoop() {
  WorkerPolicy policy(settings_.fifo_priority);
  policy.due();
  // Open while this worker runs the real-time batches due at a tick (wake_hold).
  std::optional<sys::WakeBatch> held_wakes;
  Clock::time_point held_since{};
  std::unique_lock lock(mutex_);
  // Delivers the held wakes before the worker waits or turns to other work; true when it
  // released the lock to do so (the queues must then be looked at again).
  const auto releaseWakes = [&] {
    if (!held_wakes) return false;
    lock.unlock();
    held_wakes.reset();
    lock.lock();
    return true;
  };
  const int workers = worker_count_;
  while (!stopping_) {
    std::shared_ptr<Session> session;
    Clock::duration budget{};
    const auto now = Clock::now();
    std::uint64_t ticket = 0;
    // While real-time sessions exist, background tasks leave one worker free for them: an
    // idle worker sleeping until the next due batch is woken on time even on a loaded
    // machine, where a worker busy with a slice would wait for the OS to run it again.
    const bool realtime_present = !realtime_.empty() || realtime_running_ > 0;
    const int background_cap = realtime_present && workers > 1 ? workers - 1 : workers;
    const bool background_ready = !background_.empty() && background_running_ < background_cap;
    bool realtime = false;
    if (!realtime_.empty() && realtime_.top().when <= now) {
      session = realtime_.top().session;
      ticket = realtime_.top().order;
      realtime_.pop();
      budget = settings_.realtime_budget;
      realtime = true;
    } else if (background_ready && (fast_.empty() || background_turn_)) {
      // A background slice: as short as a fast turn, so a due real-time batch waits at
      // most one slice for it.
      background_turn_ = false;
      auto task = std::move(background_.front());
      background_.pop_front();
      ++background_running_;
      lock.unlock();
      held_wakes.reset();
      policy.notDue();
      const bool more = task->runSlice(settings_.fast_slice);
      lock.lock();
      --background_running_;
      if (more && !stopping_) background_.push_back(std::move(task));
      continue;
    } else if (!fast_.empty()) {
      background_turn_ = true;
      session = std::move(fast_.front().session);
      ticket = fast_.front().ticket;
      fast_.pop_front();
      budget = settings_.fast_slice;
    } else if (!realtime_.empty()) {
      if (releaseWakes()) continue;
      policy.due();
      const auto due = realtime_.top().when;
      const bool may_spin = settings_.spin.count() > 0 && !spinning_;
      if (may_spin && due - now <= settings_.spin) {
        spinning_ = true;
        lock.unlock();
        watchTheClockUntil(due);
        lock.lock();
        spinning_ = false;
      } else {
        wakeup_.wait_until(lock, may_spin ? due - settings_.spin : due);
      }
      continue;
    } else {
      if (releaseWakes()) continue;
      policy.due();
      wakeup_.wait(lock);
      continue;
    }

    auto held = scheduled_.find(session.get());
    if (held == scheduled_.end() || held->second.ticket != ticket || held->second.running)
      continue;  // a stale entry: the session was queued again since
    held->second.running = true;
    held->second.wake_pending = false;

    if (realtime) ++realtime_running_;
    lock.unlock();
    if (realtime) {
      policy.due();
      if (!held_wakes && settings_.wake_hold.count() > 0) {
        held_wakes.emplace();
        held_since = Clock::now();
      }
    } else {
      held_wakes.reset();
      policy.notDue();
    }
    std::uint64_t steps = 0;
    const auto next = session->runBatch(budget, steps);
    steps_total_.fetch_add(steps, std::memory_order_relaxed);
    if (held_wakes && Clock::now() - held_since >= settings_.wake_hold) held_wakes.reset();
    lock.lock();
    if (realtime) --realtime_running_;
    held = scheduled_.find(session.get());
    if (held == scheduled_.end()) continue;  // the pool stopped meanwhile
    held->second.running = false;
    // Re-check under the pool lock: a resume() or wake() during runBatch must not be lost.
    if (stopping_) {
      scheduled_.erase(held);
    } else if (held->second.wake_pending && session->runnable()) {
      enqueueNowLocked(session);
    } else if (next) {
      enqueueLocked(session, *next);
    } else if (session->runnable()) {
      enqueueNowLocked(session);
    } else {
      scheduled_.erase(held);
    }
  }
}

}  // namespace amsim::engine
