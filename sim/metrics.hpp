// Online tracking and effort metrics, fed one sample at a time (constant memory, so a
// run of any length or a live session can report them at every moment).
#pragma once

#include "sim/sample.hpp"
#include "sim/scenario.hpp"

#include <array>
#include <cstdint>
#include <vector>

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

// One entry per coordinate (6 + n) in `coordinates` and `inputs`.
struct MetricsSummary {
  std::vector<CoordinateMetrics> coordinates = std::vector<CoordinateMetrics>(kDof);
  std::vector<InputMetrics> inputs = std::vector<InputMetrics>(kDof);
  std::uint64_t samples = 0;
  double t_first = 0.0;
  double t_last = 0.0;
};

class MetricsAccumulator {
 public:
  // `saturation_limits`: the actuators' limits (infinity: none); a sample whose |u_i|
  // reaches limit i counts as saturated on input i. Sized like settings.settling_tolerance
  // (the coordinate count).
  explicit MetricsAccumulator(const MetricsSettings& settings,
                              const VecN& saturation_limits = ActuatorSettings{}.limits);

  void add(const Sample& sample);
  MetricsSummary summary() const;

 private:
  MetricsSettings settings_;
  int coordinates_;
  VecN saturation_limits_;
  VecN saturated_count_;
  std::uint64_t n_ = 0;
  double t_first_ = 0.0, t_last_ = 0.0;
  VecN sum_sq_e_;
  VecN max_abs_e_;
  VecN last_e_;
  VecN inside_since_;  // start of the current run of samples with |e| <= tolerance; -1 while outside
  VecN peak_u_;
  VecN integral_u_sq_;
  VecN variation_u_;
  VecN last_u_;
  double window_first_t_ = -1.0;  // first sample time inside the chattering window
};

}  // namespace amsim::sim
