#include "server/engine/lateness_histogram.hpp"

#include <algorithm>
#include <cmath>

namespace amsim::engine {

namespace {
constexpr double kPerOctave = LatenessHistogram::kBucketsPerOctave;
// Bucket 0 holds everything up to 1 us; bucket i > 0 holds (2^((i-1)/32), 2^(i/32)] us;
// the last bucket also holds everything beyond its lower edge.
int bucketOf(double seconds) {
  const double us = seconds * 1e6;
  if (!(us > 1.0)) return 0;
  const int b = static_cast<int>(std::ceil(kPerOctave * std::log2(us)));
  return std::clamp(b, 0, LatenessHistogram::kBuckets - 1);
}
double upperEdge(int bucket) { return std::exp2(bucket / kPerOctave) * 1e-6; }
}  // namespace

double LatenessHistogram::resolution() { return std::exp2(1.0 / kPerOctave) - 1.0; }

void LatenessHistogram::add(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0.0) seconds = 0.0;
  ++buckets_[bucketOf(seconds)];
  ++count_;
  max_ = std::max(max_, seconds);
  last_ = seconds;
  sum_ += seconds;
}

void LatenessHistogram::merge(const LatenessHistogram& other) {
  for (int i = 0; i < kBuckets; ++i) buckets_[i] += other.buckets_[i];
  count_ += other.count_;
  max_ = std::max(max_, other.max_);
  last_ = other.last_;
  sum_ += other.sum_;
}

std::uint64_t LatenessHistogram::countAtOrBelow(double seconds) const {
  std::uint64_t n = 0;
  // A relative tolerance so that an edge given as 2^k us counts its own bucket.
  for (int i = 0; i < kBuckets && upperEdge(i) <= seconds * (1.0 + 1e-12); ++i) n += buckets_[i];
  return n;
}

double LatenessHistogram::quantile(double q) const {
  if (count_ == 0) return 0.0;
  const auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_)));
  std::uint64_t seen = 0;
  for (int i = 0; i < kBuckets; ++i) {
    seen += buckets_[i];
    if (seen >= std::max<std::uint64_t>(rank, 1)) {
      // The last bucket is open-ended: its edge says nothing about what it holds.
      return i == kBuckets - 1 ? max_ : std::min(upperEdge(i), max_);
    }
  }
  return max_;
}

}  // namespace amsim::engine
