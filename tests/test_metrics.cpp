// MetricsAccumulator on hand-made sample sequences whose answers are worked out by hand.
#include "sim/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace amsim::sim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Samples every 0.5 s from t = 0 with the given error and input on coordinate `i`
// (zeros elsewhere).
std::vector<Sample> sequence(int i, const std::vector<double>& e, const std::vector<double>& u) {
  std::vector<Sample> out(e.size());
  for (std::size_t k = 0; k < e.size(); ++k) {
    out[k].step = k;
    out[k].t = 0.5 * static_cast<double>(k);
    out[k].e[i] = e[k];
    out[k].u[i] = u[k];
  }
  return out;
}

MetricsSummary summarize(const std::vector<Sample>& samples, const MetricsSettings& settings = {}) {
  MetricsAccumulator acc(settings);
  for (const Sample& s : samples) acc.add(s);
  return acc.summary();
}

TEST(Metrics, TrackingErrorStatistics) {
  // t:  0    0.5   1    1.5   2    2.5   3
  const auto samples = sequence(2, {3.0, -4.0, 0.0, 1.0, -1.0, 0.0, -2.0}, std::vector<double>(7, 0.0));
  const MetricsSummary m = summarize(samples);
  EXPECT_EQ(m.samples, 7u);
  EXPECT_EQ(m.t_first, 0.0);
  EXPECT_EQ(m.t_last, 3.0);
  const CoordinateMetrics& z = m.coordinates[2];
  EXPECT_DOUBLE_EQ(z.rms, std::sqrt((9.0 + 16.0 + 0.0 + 1.0 + 1.0 + 0.0 + 4.0) / 7.0));
  EXPECT_EQ(z.max_abs, 4.0);
  EXPECT_EQ(z.final, -2.0);  // signed
  EXPECT_TRUE(std::isnan(z.settling_time)) << "the last sample is outside the band";
  // Untouched coordinates: zero error all along, settled from the first sample.
  EXPECT_EQ(m.coordinates[0].rms, 0.0);
  EXPECT_EQ(m.coordinates[0].max_abs, 0.0);
  EXPECT_EQ(m.coordinates[0].settling_time, 0.0);
}

TEST(Metrics, SettlingTimeIsTheStartOfTheLastStayInsideTheBand) {
  MetricsSettings settings;
  settings.settling_tolerance = Vec8::Constant(0.02);
  settings.settling_tolerance[5] = 0.5;
  // Coordinate 4 leaves the band at t = 1 and is back for good from t = 1.5.
  //                          0    0.5   1    1.5   2     2.5  3
  auto samples = sequence(4, {1.0, 0.01, 0.5, 0.02, -0.01, 0.0, 0.015}, std::vector<double>(7, 0.0));
  // Coordinate 5, with a wider band: inside from t = 1.
  const std::vector<double> e5 = {2.0, -0.6, 0.4, -0.5, 0.1, 0.0, 0.3};
  for (std::size_t k = 0; k < samples.size(); ++k) samples[k].e[5] = e5[k];
  const MetricsSummary m = summarize(samples, settings);
  EXPECT_EQ(m.coordinates[4].settling_time, 1.5);  // |e| = tolerance counts as inside
  EXPECT_EQ(m.coordinates[5].settling_time, 1.0);
  EXPECT_EQ(m.coordinates[4].max_abs, 1.0);
}

TEST(Metrics, InputEffortPeakIntegralAndChattering) {
  MetricsSettings settings;
  settings.chattering_window_start = 1.0;
  // u is held from each sample to the next.
  //                   t:   0     0.5  1    1.5   2    2.5   3
  const auto samples = sequence(6, std::vector<double>(7, 0.0), {10.0, 0.0, 1.0, -1.0, 1.0, -1.0, 1.0});
  const MetricsSummary m = summarize(samples, settings);
  const InputMetrics& q1 = m.inputs[6];
  EXPECT_EQ(q1.peak_abs, 10.0);
  // 0.5 s x (100 + 0 + 1 + 1 + 1 + 1); the last sample's u is not yet applied over time.
  EXPECT_DOUBLE_EQ(q1.integral_sq, 52.0);
  // Total variation counted on intervals starting at t >= 1: 4 jumps of 2 over 2 s.
  EXPECT_DOUBLE_EQ(q1.chattering, 4.0);
  EXPECT_EQ(m.inputs[0].chattering, 0.0);
}

TEST(Metrics, ChatteringWindowExcludesTheInitialTransient) {
  MetricsSettings settings;
  settings.chattering_window_start = 0.0;
  const auto samples = sequence(0, std::vector<double>(5, 0.0), {1e5, 0.0, 1.0, 0.0, 1.0});
  // From t = 0: (1e5 + 1 + 1 + 1) over 2 s.
  EXPECT_DOUBLE_EQ(summarize(samples, settings).inputs[0].chattering, (1e5 + 3.0) / 2.0);
  // From t = 0.5: (1 + 1 + 1) over 1.5 s.
  settings.chattering_window_start = 0.5;
  EXPECT_DOUBLE_EQ(summarize(samples, settings).inputs[0].chattering, 2.0);
}

TEST(Metrics, ChatteringIsUndefinedBeforeTheWindow) {
  MetricsSettings settings;
  settings.chattering_window_start = 5.0;
  const auto samples = sequence(1, std::vector<double>(7, 0.1), {1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0});
  EXPECT_TRUE(std::isnan(summarize(samples, settings).inputs[1].chattering));
}

// A non-finite error in the last sample shows in the summary instead of vanishing.
TEST(Metrics, ANonFiniteLastErrorIsNotHidden) {
  const MetricsSummary m = summarize(sequence(7, {0.1, 0.2, kNaN}, {0.0, 0.0, 0.0}));
  EXPECT_TRUE(std::isnan(m.coordinates[7].max_abs));
  EXPECT_TRUE(std::isnan(m.coordinates[7].rms));
  EXPECT_TRUE(std::isnan(m.coordinates[7].final));
  EXPECT_TRUE(std::isnan(m.coordinates[7].settling_time));
}

TEST(Metrics, EmptyAndSingleSample) {
  const MetricsSummary empty = MetricsAccumulator(MetricsSettings{}).summary();
  EXPECT_EQ(empty.samples, 0u);
  const MetricsSummary one = summarize(sequence(3, {-0.25}, {7.0}));
  EXPECT_EQ(one.samples, 1u);
  EXPECT_EQ(one.coordinates[3].rms, 0.25);
  EXPECT_EQ(one.coordinates[3].final, -0.25);
  EXPECT_EQ(one.inputs[3].peak_abs, 7.0);
  EXPECT_EQ(one.inputs[3].integral_sq, 0.0);
}

// Non-uniform spacing (a live session can sample at any times): each u is weighted by
// the time it was held.
TEST(Metrics, IntegralWeightsEachInputByItsHoldTime) {
  std::vector<Sample> samples(3);
  samples[0].t = 0.0, samples[0].u[0] = 2.0;
  samples[1].t = 0.1, samples[1].u[0] = 3.0;
  samples[2].t = 1.1, samples[2].u[0] = 100.0;
  EXPECT_DOUBLE_EQ(summarize(samples).inputs[0].integral_sq, 0.1 * 4.0 + 1.0 * 9.0);
}

}  // namespace
}  // namespace amsim::sim
