#include "server/cli/progress.hpp"

#include <cstdio>
#include <numeric>
#include <unistd.h>

namespace amsim::cli {

ProgressBar::ProgressBar(std::string label, int parts)
    : label_(std::move(label)), enabled_(isatty(STDERR_FILENO) == 1), fractions_(parts, 0.0) {}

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

void ProgressBar::draw() {
  const double total = std::accumulate(fractions_.begin(), fractions_.end(), 0.0) / fractions_.size();
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(total * kWidth + 0.5);
  std::string bar(filled, '#');
  bar.resize(kWidth, '.');
  std::fprintf(stderr, "\r%s [%s] %3.0f%%", label_.c_str(), bar.c_str(), total * 100.0);
  std::fflush(stderr);
}

void ProgressBar::finish() {
  if (!enabled_) return;
  std::lock_guard lock(mutex_);
  if (finished_) return;
  finished_ = true;
  std::fprintf(stderr, "\r%*s\r", static_cast<int>(label_.size()) + 40, "");
  std::fflush(stderr);
}

}  // namespace amsim::cli
