#include "server/cli/progress.hpp"

#include <algorithm>
#include <cstdio>
#include <numeric>
#include <unistd.h>

namespace amsim::cli {

ProgressBar::ProgressBar(std::string label, int parts)
    : label_(std::move(label)), enabled_(isatty(STDERR_FILENO) == 1), fractions_(parts, 0.0) {}

ProgressBar::ProgressBar(std::string label, std::uint64_t total, int slots, std::string unit)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      enabled_(isatty(STDERR_FILENO) == 1),
      total_tasks_(std::max<std::uint64_t>(total, 1)),
      fractions_(slots, 0.0) {}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::update(int part, double fraction_done) {
  if (!enabled_) return;
  std::lock_guard lock(mutex_);
  fractions_[part] = fraction_done;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_draw_ < std::chrono::milliseconds(100)) return;  // keep the terminal calm
  last_draw_ = now;
  draw();
}

void ProgressBar::complete(int slot) {
  if (!enabled_) return;
  std::lock_guard lock(mutex_);
  fractions_[slot] = 0.0;
  ++done_;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  draw();
}

void ProgressBar::draw() {
  const double in_flight = std::accumulate(fractions_.begin(), fractions_.end(), 0.0);
  const double total = total_tasks_ > 0 ? std::min(1.0, (static_cast<double>(done_) + in_flight) / total_tasks_)
                                        : in_flight / fractions_.size();
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(total * kWidth + 0.5);
  std::string bar(filled, '#');
  bar.resize(kWidth, '.');
  std::string counts;
  if (!unit_.empty()) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    char buf[128];
    std::snprintf(buf, sizeof buf, " %llu/%llu %s, %.3g %s/s", static_cast<unsigned long long>(done_),
                  static_cast<unsigned long long>(total_tasks_), unit_.c_str(),
                  elapsed > 0 ? static_cast<double>(done_) / elapsed : 0.0, unit_.c_str());
    counts = buf;
    if (total > 0.0 && elapsed > 0.2) {  // a rate needs a moment of history
      std::snprintf(buf, sizeof buf, ", ETA %.0f s   ", elapsed * (1.0 - total) / total);
      counts += buf;
    }
  }
  std::fprintf(stderr, "\r%s [%s] %3.0f%%%s", label_.c_str(), bar.c_str(), total * 100.0, counts.c_str());
  std::fflush(stderr);
}

void ProgressBar::finish() {
  if (!enabled_) return;
  std::lock_guard lock(mutex_);
  if (finished_) return;
  finished_ = true;
  std::fprintf(stderr, "\r%*s\r", static_cast<int>(label_.size()) + (unit_.empty() ? 40 : 110), "");
  std::fflush(stderr);
}

}  // namespace amsim::cli
