#include "sim/metrics.hpp"

#include <cmath>
#include <limits>

namespace amsim::sim {

MetricsAccumulator::MetricsAccumulator(const MetricsSettings& settings, const VecN& saturation_limits)
    : settings_(settings),
      coordinates_(static_cast<int>(settings.settling_tolerance.size())),
      saturation_limits_(saturation_limits),
      saturated_count_(VecN::Zero(coordinates_)),
      sum_sq_e_(VecN::Zero(coordinates_)),
      max_abs_e_(VecN::Zero(coordinates_)),
      last_e_(VecN::Zero(coordinates_)),
      inside_since_(VecN::Constant(coordinates_, -1.0)),
      peak_u_(VecN::Zero(coordinates_)),
      integral_u_sq_(VecN::Zero(coordinates_)),
      variation_u_(VecN::Zero(coordinates_)),
      last_u_(VecN::Zero(coordinates_)) {}

void MetricsAccumulator::add(const Sample& s) {
  if (n_ == 0) {
    t_first_ = s.t;
  } else {
    const double h = s.t - t_last_;
    integral_u_sq_ += h * last_u_.cwiseAbs2();
    if (t_last_ >= settings_.chattering_window_start) variation_u_ += (s.u - last_u_).cwiseAbs();
  }
  if (window_first_t_ < 0.0 && s.t >= settings_.chattering_window_start) window_first_t_ = s.t;
  for (int i = 0; i < coordinates_; ++i) {
    const double ae = std::abs(s.e[i]);
    sum_sq_e_[i] += s.e[i] * s.e[i];
    if (std::isnan(ae) || ae > max_abs_e_[i]) max_abs_e_[i] = ae;  // a NaN stays once seen
    if (!(ae <= settings_.settling_tolerance[i])) inside_since_[i] = -1.0;
    else if (inside_since_[i] < 0.0) inside_since_[i] = s.t;
    const double au = std::abs(s.u[i]);
    if (std::isnan(au) || au > peak_u_[i]) peak_u_[i] = au;
    if (au >= saturation_limits_[i]) saturated_count_[i] += 1.0;
  }
  last_e_ = s.e;
  last_u_ = s.u;
  t_last_ = s.t;
  ++n_;
}

MetricsSummary MetricsAccumulator::summary() const {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  MetricsSummary out;
  out.samples = n_;
  out.t_first = t_first_;
  out.t_last = t_last_;
  out.coordinates.assign(coordinates_, CoordinateMetrics{});
  out.inputs.assign(coordinates_, InputMetrics{});
  if (n_ == 0) return out;
  const double window = window_first_t_ >= 0.0 ? t_last_ - window_first_t_ : 0.0;
  for (int i = 0; i < coordinates_; ++i) {
    CoordinateMetrics& c = out.coordinates[i];
    c.rms = std::sqrt(sum_sq_e_[i] / static_cast<double>(n_));
    c.max_abs = max_abs_e_[i];
    c.final = last_e_[i];
    c.settling_time = inside_since_[i] >= 0.0 ? inside_since_[i] : kNaN;
    InputMetrics& u = out.inputs[i];
    u.peak_abs = peak_u_[i];
    u.integral_sq = integral_u_sq_[i];
    u.chattering = window > 0.0 ? variation_u_[i] / window : kNaN;
    u.saturated_fraction = saturated_count_[i] / static_cast<double>(n_);
  }
  return out;
}

}  // namespace amsim::sim
