// Waiting in the engine's unit tests: poll a condition until it holds or a deadline passes
// (generous, so a loaded machine only makes a test slower, never wrong).
#pragma once

#include <chrono>
#include <functional>
#include <thread>

namespace amsim::engine {

inline bool waitUntil(const std::function<bool()>& condition,
                      std::chrono::steady_clock::duration deadline = std::chrono::seconds(60)) {
  const auto until = std::chrono::steady_clock::now() + deadline;
  while (!condition()) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

}  // namespace amsim::engine
