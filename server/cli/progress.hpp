// A progress bar on standard error, shown only when it is a terminal (never in pipes,
// logs or CI). Thread-safe: several runs may report into one bar.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

namespace amsim::cli {

class ProgressBar {
 public:
  // `parts` runs contribute equally to the bar.
  ProgressBar(std::string label, int parts);
  // `total` equal tasks run `slots` at a time, counted in `unit`s: the bar also shows how
  // many are done, the rate and the time left ("12/200 runs, 3.1 runs/s, ETA 61 s").
  // update(slot, f) reports the task in that slot; complete(slot) counts it as done.
  ProgressBar(std::string label, std::uint64_t total, int slots, std::string unit);
  ~ProgressBar();

  bool enabled() const { return enabled_; }
  void update(int part, double fraction_done);
  void complete(int slot);
  void finish();

 private:
  void draw();

  std::string label_;
  std::string unit_;
  bool enabled_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::uint64_t total_tasks_ = 0;  // counted mode when > 0
  std::uint64_t done_ = 0;
  std::mutex mutex_;
  std::vector<double> fractions_;
  std::chrono::steady_clock::time_point last_draw_{};
  bool finished_ = false;
};

}  // namespace amsim::cli
