// Distribution of real-time lateness (per batch, how long after its wall-clock due
// instant the batch's latest step was computed), in logarithmic buckets: 32 per octave of
// microseconds from 1 us to about 33 s, so a quantile is known to within 2.2 % (its
// `resolution`), at constant memory (3.2 KiB) per histogram and no allocation on add.
#pragma once

#include <array>
#include <cstdint>

namespace amsim::engine {

class LatenessHistogram {
 public:
  static constexpr int kBucketsPerOctave = 32;
  static constexpr int kOctaves = 25;  // 2^25 us is about 33.5 s
  static constexpr int kBuckets = 1 + kBucketsPerOctave * kOctaves;

  // The relative width of a bucket: a quantile's true value lies in
  // (quantile / (1 + resolution), quantile].
  static double resolution();

  void add(double seconds);
  void merge(const LatenessHistogram& other);
  std::uint64_t count() const { return count_; }
  double max() const { return max_; }
  double last() const { return last_; }
  double sum() const { return sum_; }
  // Upper edge (seconds) of the bucket holding the q-quantile, at most max(); 0 when empty.
  double quantile(double q) const;
  // Values in buckets whose upper edge is at most `seconds` (exact at the edges
  // 2^(k/32) us, e.g. powers of two microseconds): a Prometheus "le" bucket.
  std::uint64_t countAtOrBelow(double seconds) const;

 private:
  std::array<std::uint32_t, kBuckets> buckets_{};
  std::uint64_t count_ = 0;
  double max_ = 0.0;
  double last_ = 0.0;
  double sum_ = 0.0;
};

}  // namespace amsim::engine
