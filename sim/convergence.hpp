// The discretization check: a scenario run at dt, dt/2 and dt/4 (in parallel threads), and
// per metric and coordinate how much the dt-run's value moves when the step is refined.
// The CLI (`--convergence`), fast sessions over the API and study runners call
// checkConvergence(); io::convergenceToJson() (server/io/result_json.hpp) is the
// `convergence` object they all report. It needs only sim/, so every layer above can use it.
//
// For one metric with values m1, m2, m4 at dt, dt/2, dt/4, d1 = m2 - m1, d2 = m4 - m2:
//   relative_change = |d1| / |m2|
//   order           = log2(|d1| / |d2|)          (the observed order of convergence)
//   error_estimate  = |d1| 2^p / (2^p - 1)        (Richardson: m1 - m(dt -> 0) when
//                                                  m(h) = m0 + C h^p; |d1| when d2 = 0)
//   converged       = error_estimate <= tolerance |m4|
// When the differences do not shrink (p <= 0, or a run diverged) the runs are not in the
// asymptotic range: the estimate is undefined and the metric is not converged. Values that
// agree exactly are converged with error 0.
#pragma once

#include "sim/runner.hpp"
#include "sim/scenario.hpp"

#include <array>
#include <exception>
#include <functional>
#include <string>
#include <vector>

namespace amsim::sim {

struct ConvergenceOptions {
  double tolerance = 0.01;  // relative discretization error below which a metric is converged
};

struct ConvergenceEntry {
  double relative_change = 0.0;  // NaN when undefined
  double order = 0.0;            // NaN when undefined (no change, or an exact agreement)
  double error_estimate = 0.0;   // NaN when the runs are not in the asymptotic range
  bool converged = false;
};

// The metrics the check covers, in report order (names as in the run result's JSON).
inline constexpr std::array<const char*, 5> kConvergenceMetrics = {"rms", "max_abs", "final", "peak_u",
                                                                   "integral_u_sq"};
inline constexpr int kConvergenceMetricCount = static_cast<int>(kConvergenceMetrics.size());

struct ConvergenceReport {
  std::array<double, 3> dt{};               // dt, dt/2, dt/4
  double tolerance = 0.01;
  std::array<RunResult, 3> runs;       // runs[0] is the scenario as given
  std::vector<std::string> coordinate_names;  // the scenario's, one per entry of a metric
  std::array<std::vector<ConvergenceEntry>, kConvergenceMetricCount> entries{};  // [metric][coordinate]

  // The value of metric m (index into kConvergenceMetrics) of coordinate i in run r.
  double value(int r, int m, int i) const;
  bool converged() const;  // every entry
};

// One metric's entry from its three values.
ConvergenceEntry convergenceEntry(double m_dt, double m_half, double m_quarter, double tolerance);

struct ConvergenceCallbacks {
  std::function<void(int run, double fraction)> on_progress;  // from each run's thread
  std::function<void(const Sample&)> on_dt_sample;       // every sample of the dt-run
  // Polled now and then from each run's thread; true ends the check early with
  // ConvergenceCancelled.
  std::function<bool()> cancelled;
};

struct ConvergenceCancelled : std::exception {
  const char* what() const noexcept override { return "the convergence check was cancelled"; }
};

// Checks that the scenario can run at dt/2 and dt/4 too; throws amError naming the
// field (e.g. a controller.sample_period that is not a whole multiple of dt/4).
void validateForConvergence(const Scenario& scenario);

// The scenario at dt, dt/2 and dt/4 exactly (controller.sample_period kept).
std::array<Scenario, 3> convergenceScenarios(const Scenario& scenario);

// The report from the three runs of convergenceScenarios(), however they were run (in
// parallel threads here, sliced on the server's workers for a study).
ConvergenceReport convergenceReport(const Scenario& scenario, std::array<RunResult, 3> runs,
                                    const ConvergenceOptions& options = {});

// Runs the three steps in parallel threads. controller.sample_period is kept (a physical
// property of the controller), so it must be a whole multiple of dt/4. Throws
// amError when the scenario is invalid at any of the steps or has no finite duration.
ConvergenceReport checkConvergence(const Scenario& scenario, const ConvergenceOptions& options = {},
                                   const ConvergenceCallbacks& callbacks = {});

// A plain-text table per metric: the three values, the change, the order, the estimate.
std::string convergenceTable(const ConvergenceReport& report);

}  // namespace amsim::sim
