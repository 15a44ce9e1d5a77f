#include "server/engine/simulation_pool.hpp"

namespace amsim::engine {

SimulationPool::SimulationPool(const PoolSettings& settings) : settings_(settings) {
  int n = settings.workers;
  if (n <= 0) n = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (int i = 0; i < n; ++i) threads_.emplace_back([this] { workerLoop(); });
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
  scheduled_.clear();
}

void SimulationPool::enqueueLocked(const std::shared_ptr<Session>& session, Clock::time_point when) {
  if (when == Clock::time_point::min()) fast_.push_back(session);
  else realtime_.push({when, order_++, session});
}

void SimulationPool::schedule(const std::shared_ptr<Session>& session) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_ || !session->runnable()) return;
    if (!scheduled_.insert(session.get()).second) return;
    enqueueLocked(session, session->mode() == RunMode::kFast ? Clock::time_point::min() : Clock::now());
  }
  wakeup_.notify_one();
}

void SimulationPool::workerLoop() {
  std::unique_lock lock(mutex_);
  while (!stopping_) {
    std::shared_ptr<Session> session;
    Clock::duration budget{};
    const auto now = Clock::now();
    if (!realtime_.empty() && realtime_.top().when <= now) {
      session = realtime_.top().session;
      realtime_.pop();
      budget = settings_.realtime_budget;
    } else if (!fast_.empty()) {
      session = std::move(fast_.front());
      fast_.pop_front();
      budget = settings_.fast_slice;
    } else if (!realtime_.empty()) {
      wakeup_.wait_until(lock, realtime_.top().when);
      continue;
    } else {
      wakeup_.wait(lock);
      continue;
    }

    lock.unlock();
    std::uint64_t steps = 0;
    const auto next = session->runBatch(budget, steps);
    steps_total_.fetch_add(steps, std::memory_order_relaxed);
    lock.lock();
    // Re-check under the pool lock: a resume() between runBatch and here must not be lost.
    if (next) {
      enqueueLocked(session, *next);
    } else if (session->runnable() && !stopping_) {
      enqueueLocked(session, session->mode() == RunMode::kFast ? Clock::time_point::min() : Clock::now());
    } else {
      scheduled_.erase(session.get());
    }
  }
}

}  // namespace amsim::engine
