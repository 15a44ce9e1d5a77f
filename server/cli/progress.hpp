// A progress bar on standard error, shown only when it is a terminal (never in pipes,
// logs or CI). Thread-safe: several runs may report into one bar.
#pragma once

#include <atomic>
#include <chrono>
#include <mutex>
#include <string>
#include <vector>

namespace amsim::cli {

class ProgressBar {
 public:
  // `parts` runs contribute equally to the bar. With a `unit` ("runs"), the bar also shows
  // how many parts are done, the rate and the time left: "12/200 runs, 3.1 runs/s, ETA 61 s".
  ProgressBar(std::string label, int parts, std::string unit = "");
  ~ProgressBar();

  bool enabled() const { return enabled_; }
  void update(int part, double fraction_done);
  void finish();

 private:
  void draw();

  std::string label_;
  std::string unit_;
  bool enabled_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  int done_ = 0;
  std::mutex mutex_;
  std::vector<double> fractions_;
  std::chrono::steady_clock::time_point last_draw_{};
  bool finished_ = false;
};

}  // namespace amsim::cli
