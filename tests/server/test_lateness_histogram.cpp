// The lateness histogram's quantiles against exact ones, within its stated resolution.
#include "server/engine/lateness_histogram.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace {

using amsim::engine::LatenessHistogram;

// The exact q-quantile as the histogram ranks it: the ceil(q n)-th smallest value.
double exactQuantile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(values.size())));
  return values[std::max<std::size_t>(rank, 1) - 1];
}

TEST(LatenessHistogram, EmptyHasNoQuantile) {
  const LatenessHistogram h;
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.quantile(0.99), 0.0);
}

TEST(LatenessHistogram, ResolutionIsAboutTwoPercent) {
  EXPECT_NEAR(LatenessHistogram::resolution(), 0.0219, 1e-4);
}

TEST(LatenessHistogram, QuantilesLieWithinTheResolutionAboveTheExactValue) {
  std::mt19937_64 rng(7);
  // Lateness-like: mostly tens of microseconds, a tail into milliseconds.
  std::lognormal_distribution<double> draw(std::log(80e-6), 1.2);
  std::vector<double> values;
  LatenessHistogram h;
  for (int i = 0; i < 100000; ++i) {
    values.push_back(draw(rng));
    h.add(values.back());
  }
  for (const double q : {0.5, 0.9, 0.99, 0.999}) {
    const double exact = exactQuantile(values, q);
    const double reported = h.quantile(q);
    EXPECT_GE(reported, exact) << "q " << q;
    EXPECT_LE(reported, exact * (1.0 + LatenessHistogram::resolution()) * (1.0 + 1e-12)) << "q " << q;
  }
  EXPECT_EQ(h.max(), *std::max_element(values.begin(), values.end()));
}

TEST(LatenessHistogram, NeighboursOfAMillisecondAreTold) {
  // The old 8-per-octave buckets reported 1.00 ms and 1.08 ms alike.
  LatenessHistogram a;
  LatenessHistogram b;
  for (int i = 0; i < 100; ++i) {
    a.add(1.00e-3);
    b.add(1.05e-3);
  }
  a.add(2e-3);
  b.add(2e-3);
  EXPECT_LT(a.quantile(0.5), b.quantile(0.5));
}

TEST(LatenessHistogram, PowerOfTwoMicrosecondEdgesAreExact) {
  LatenessHistogram h;
  h.add(1024e-6);
  h.add(1025e-6);
  h.add(0.5e-6);
  EXPECT_EQ(h.countAtOrBelow(1e-6), 1u);
  EXPECT_EQ(h.countAtOrBelow(1024e-6), 2u);
  EXPECT_EQ(h.countAtOrBelow(2048e-6), 3u);
}

TEST(LatenessHistogram, BeyondTheLastBucketTheMaximumIsReported) {
  LatenessHistogram h;
  h.add(100.0);
  EXPECT_EQ(h.quantile(0.5), 100.0);
}

TEST(LatenessHistogram, BadValuesCountAsOnTime) {
  LatenessHistogram h;
  h.add(-1.0);
  h.add(std::nan(""));
  EXPECT_EQ(h.count(), 2u);
  EXPECT_EQ(h.max(), 0.0);
  EXPECT_EQ(h.quantile(1.0), 0.0);
}

TEST(LatenessHistogram, MergeEqualsAddingEverything) {
  LatenessHistogram a;
  LatenessHistogram b;
  LatenessHistogram all;
  for (int i = 1; i <= 1000; ++i) {
    const double v = i * 3.7e-6;
    (i % 3 == 0 ? a : b).add(v);
    all.add(v);
  }
  a.merge(b);
  EXPECT_EQ(a.count(), all.count());
  EXPECT_EQ(a.max(), all.max());
  for (const double q : {0.1, 0.5, 0.99}) EXPECT_EQ(a.quantile(q), all.quantile(q));
}

}  // namespace
