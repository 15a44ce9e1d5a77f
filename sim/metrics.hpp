// Online tracking and effort metrics, fed one sample at a time (constant memory, so a
// run of any length or a live session can report them at every moment).
#pragma once

#include "sim/sample.hpp"
#include "sim/scenario.hpp"

#include <array>
#include <cstdint>

namespace amsim::sim {

struct CoordinateMetrics {
  double rms = 0.0;           // sqrt(mean e^2) over the samples
  double max_abs = 0.0;       // max |e|
  double final = 0.0;         // e at the last sample (signed)
  double settling_time = 0.0; // first time after which |e| stays within the tolerance;
                              // NaN when the last sample is outside it
};

struct InputMetrics {
  double peak_abs = 0.0;      // max |u|
  double integral_sq = 0.0;   // integral of u^2 dt (u is held between samples)
  double chattering = 0.0;    // total variation of u per second after the window start;
                              // NaN when the run has not reached past it
  double saturated_fraction = 0.0;  // share of the samples at which |u| is at its
                                    // actuator limit (0 without a limit)
};

struct MetricsSummary {
  std::array<CoordinateMetrics, kDof> coordinates{};
  std::array<InputMetrics, kDof> inputs{};
  std::uint64_t samples = 0;
  double t_first = 0.0;
  double t_last = 0.0;
};

class MetricsAccumulator {
 public:
  // `saturation_limits`: the actuators' limits (infinity: none); a sample whose |u_i|
  // reaches limit i counts as saturated on input i.
  explicit MetricsAccumulator(const MetricsSettings& settings,
                              const Vec8& saturation_limits = ActuatorSettings{}.limits);

  void add(const Sample& sample);
  MetricsSummary summary() const;

 private:
  MetricsSettings settings_;
  Vec8 saturation_limits_;
  Vec8 saturated_count_ = Vec8::Zero();
  std::uint64_t n_ = 0;
  double t_first_ = 0.0, t_last_ = 0.0;
  Vec8 sum_sq_e_ = Vec8::Zero();
  Vec8 max_abs_e_ = Vec8::Zero();
  Vec8 last_e_ = Vec8::Zero();
  Vec8 inside_since_ = Vec8::Constant(-1.0);  // start of the current run of samples with
                                              // |e| <= tolerance; -1 while outside
  Vec8 peak_u_ = Vec8::Zero();
  Vec8 integral_u_sq_ = Vec8::Zero();
  Vec8 variation_u_ = Vec8::Zero();
  Vec8 last_u_ = Vec8::Zero();
  double window_first_t_ = -1.0;  // first sample time inside the chattering window
};

}  // namespace amsim::sim
