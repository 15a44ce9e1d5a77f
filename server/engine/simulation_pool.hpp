// The simulation workers: a fixed set of threads, separate from the network I/O threads,
// that advance sessions. Real-time sessions sit in a deadline heap and run when their next
// batch is due; fast sessions take turns in a round-robin queue, each for a short slice,
// so they share the cores fairly and never delay a due real-time batch by more than one
// slice. Background tasks (study runs) take slices too, at a lower priority than due
// real-time batches, alternating with fast sessions when both wait, and on one worker
// fewer than the pool has while real-time sessions exist.
#pragma once

#include "server/engine/session.hpp"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <queue>
#include <thread>
#include <unordered_map>
#include <vector>

namespace amsim::engine {

struct PoolSettings {
  int workers = 0;                                       // 0 = one per core
  std::chrono::microseconds fast_slice{500};             // wall time per fast turn
  std::chrono::microseconds realtime_budget{2000};       // cap per real-time batch
  // Opt-in real-time scheduling (serve --realtime-priority): the workers wait for due
  // batches and run them under SCHED_FIFO at this priority (0 = the normal policy), and
  // run fast sessions and background slices under the normal policy, so that work which
  // is not due never keeps the API's and the writers' threads from a core.
  int fifo_priority = 0;
  // How long before a due batch an idle worker stops sleeping and watches the clock
  // instead (0 = it sleeps until the batch is due): a sleeping thread wakes some tens of
  // microseconds after its deadline, a watching one at it. One worker watches at a time.
  std::chrono::microseconds spin{0};
  // How long a worker running the real-time batches due at a tick holds back the wakes of
  // the I/O threads their frames go to (sys::WakeBatch), so that each thread wakes once for
  // many sessions instead of once per session; the first frame of a tick leaves at most
  // this much later. 0 = every push wakes its thread at once.
  std::chrono::microseconds wake_hold{100};
};

// Work that is not a session but shares the workers in slices (a study's run slot).
class BackgroundTask {
 public:
  virtual ~BackgroundTask() = default;
  // Works for about `budget` of wall time; false when it has nothing more to do (the pool
  // then forgets it).
  virtual bool runSlice(std::chrono::steady_clock::duration budget) = 0;
};

class SimulationPool final : public SessionScheduler {
 public:
  explicit SimulationPool(const PoolSettings& settings);
  ~SimulationPool() override;  // stops and joins the workers
  SimulationPool(const SimulationPool&) = delete;
  SimulationPool& operator=(const SimulationPool&) = delete;

  // Makes a runnable session run (no-op when already scheduled or running).
  void schedule(const std::shared_ptr<Session>& session) override;
  void wake(const std::shared_ptr<Session>& session) override;
  // Queues a background task; it runs slice after slice until it says it is done.
  void submit(std::shared_ptr<BackgroundTask> task);
  void stop();

  int workers() const { return worker_count_; }
  const PoolSettings& settings() const { return settings_; }
  std::uint64_t stepsTotal() const { return steps_total_.load(std::memory_order_relaxed); }

 private:
  using Clock = Session::Clock;
  struct Due {
    Clock::time_point when;
    std::uint64_t order;  // also the ticket: only a session's latest queue entry is live
    std::shared_ptr<Session> session;
    bool operator>(const Due& o) const { return when != o.when ? when > o.when : order > o.order; }
  };
  struct Turn {
    std::shared_ptr<Session> session;
    std::uint64_t ticket;
  };
  // A session the pool holds: queued under `ticket`, or being advanced by a worker.
  struct Held {
    std::uint64_t ticket = 0;
    bool running = false;
    bool wake_pending = false;  // woken while running: queue it to run now afterwards
  };
  void workerLoop();
  void enqueueLocked(const std::shared_ptr<Session>& session, Clock::time_point when);
  void enqueueNowLocked(const std::shared_ptr<Session>& session);

  PoolSettings settings_;
  std::mutex mutex_;
  std::condition_variable wakeup_;
  std::priority_queue<Due, std::vector<Due>, std::greater<Due>> realtime_;
  std::deque<Turn> fast_;
  std::deque<std::shared_ptr<BackgroundTask>> background_;
  bool background_turn_ = false;  // alternates fast sessions and background tasks
  int background_running_ = 0;    // background slices being run
  int realtime_running_ = 0;      // real-time batches being run
  int worker_count_ = 0;          // set before the threads start
  bool spinning_ = false;         // a worker watches the clock for the next due batch
  std::unordered_map<const Session*, Held> scheduled_;  // queued or being advanced
  std::uint64_t order_ = 0;
  bool stopping_ = false;
  std::atomic<std::uint64_t> steps_total_{0};
  std::vector<std::thread> threads_;
};

}  // namespace amsim::engine
