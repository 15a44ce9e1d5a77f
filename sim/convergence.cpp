#include "sim/convergence.hpp"

#include "sim/core/error.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <thread>

namespace amsim::sim {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double metricValue(const MetricsSummary& m, int metric, int i) {
  const auto& c = m.coordinates[i];
  const auto& u = m.inputs[i];
  switch (metric) {
    case 0: return c.rms;
    case 1: return c.max_abs;
    case 2: return c.final;
    case 3: return u.peak_abs;
    default: return u.integral_sq;
  }
}

std::string fmt(double v) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

}  // namespace

double ConvergenceReport::value(int r, int m, int i) const { return metricValue(runs[r].metrics, m, i); }

bool ConvergenceReport::converged() const {
  for (const auto& metric : entries)
    for (const ConvergenceEntry& e : metric)
      if (!e.converged) return false;
  return true;
}

ConvergenceEntry convergenceEntry(double m1, double m2, double m4, double tolerance) {
  ConvergenceEntry e;
  if (!std::isfinite(m1) || !std::isfinite(m2) || !std::isfinite(m4)) {
    e.relative_change = e.order = e.error_estimate = kNaN;
    return e;
  }
  const double d1 = std::abs(m2 - m1), d2 = std::abs(m4 - m2);
  e.relative_change = d1 == 0.0 ? 0.0 : (m2 != 0.0 ? d1 / std::abs(m2) : kNaN);
  if (d1 == 0.0 && d2 == 0.0) {  // exact agreement: nothing left to estimate
    e.order = kNaN;
    e.error_estimate = 0.0;
    e.converged = true;
    return e;
  }
  if (d2 == 0.0) {  // the two finer runs agree: their value is the limit
    e.order = kNaN;
    e.error_estimate = d1;
  } else if (d1 == 0.0) {  // the coarse pair agrees by chance while the fine pair moves
    e.order = kNaN;
    e.error_estimate = kNaN;
  } else {
    e.order = std::log2(d1 / d2);
    const double r = std::exp2(e.order);
    e.error_estimate = e.order > 0.0 ? d1 * r / (r - 1.0) : kNaN;
  }
  e.converged = std::isfinite(e.error_estimate) && e.error_estimate <= tolerance * std::abs(m4);
  return e;
}

void validateForConvergence(const Scenario& scenario) {
  if (!std::isfinite(scenario.duration))
    throw rangeError("duration", "a convergence check needs a finite duration");
  for (int r = 0; r < 3; ++r) {
    Scenario s = scenario;
    s.dt = std::ldexp(scenario.dt, -r);
    try {
      validateScenario(s);
    } catch (const Error& e) {
      throw Error(e.kind(), e.code(), std::string(e.what()) + " (at the convergence check's dt = " + fmt(s.dt) + " s)",
                  e.path());
    }
  }
}

std::array<Scenario, 3> convergenceScenarios(const Scenario& scenario) {
  std::array<Scenario, 3> scenarios{scenario, scenario, scenario};
  for (int r = 0; r < 3; ++r) scenarios[r].dt = std::ldexp(scenario.dt, -r);  // dt, dt/2, dt/4, exactly
  return scenarios;
}

namespace {

void checkTolerance(const ConvergenceOptions& options) {
  if (!(options.tolerance > 0.0) || !std::isfinite(options.tolerance))
    throw rangeError("convergence.tolerance", "the convergence tolerance must be a finite number > 0");
}

}  // namespace

ConvergenceReport convergenceReport(const Scenario& scenario, std::array<RunResult, 3> runs,
                                    const ConvergenceOptions& options) {
  checkTolerance(options);
  ConvergenceReport report;
  report.tolerance = options.tolerance;
  for (int r = 0; r < 3; ++r) report.dt[r] = std::ldexp(scenario.dt, -r);
  report.runs = std::move(runs);
  const bool all_finished = report.runs[0].status == RunStatus::kFinished &&
                            report.runs[1].status == RunStatus::kFinished &&
                            report.runs[2].status == RunStatus::kFinished;
  report.coordinate_names = coordinateNames(scenario);
  const int n = static_cast<int>(report.coordinate_names.size());
  for (int m = 0; m < kConvergenceMetricCount; ++m) {
    report.entries[m].resize(n);
    for (int i = 0; i < n; ++i) {
      ConvergenceEntry e = convergenceEntry(report.value(0, m, i), report.value(1, m, i), report.value(2, m, i),
                                            options.tolerance);
      if (!all_finished) e.converged = false;  // a diverged run's metrics cover another window
      report.entries[m][i] = e;
    }
  }
  return report;
}

ConvergenceReport checkConvergence(const Scenario& scenario, const ConvergenceOptions& options,
                                   const ConvergenceCallbacks& callbacks) {
  checkTolerance(options);
  validateForConvergence(scenario);
  const std::array<Scenario, 3> scenarios = convergenceScenarios(scenario);
  std::array<RunResult, 3> runs;
  std::array<std::exception_ptr, 3> failures;
  {
    // std::thread joined by hand: clang's C++20 with this libstdc++ (the fuzz build) has no
    // std::jthread.
    std::array<std::thread, 3> workers;
    for (int r = 0; r < 3; ++r) {
      workers[r] = std::thread([&, r] {
        RunCallbacks run_callbacks;
        if (callbacks.on_progress || callbacks.cancelled)
          run_callbacks.on_progress = [&, r](double f) {
            if (callbacks.cancelled && callbacks.cancelled()) throw ConvergenceCancelled();
            if (callbacks.on_progress) callbacks.on_progress(r, f);
          };
        if (r == 0) run_callbacks.on_sample = callbacks.on_dt_sample;
        try {
          runs[r] = runScenario(scenarios[r], run_callbacks);
        } catch (...) {  // rethrown from the calling thread once every run has ended
          failures[r] = std::current_exception();
        }
      });
    }
    for (auto& worker : workers) worker.join();
  }
  for (const std::exception_ptr& failure : failures)
    if (failure) std::rethrow_exception(failure);
  return convergenceReport(scenario, std::move(runs), options);
}

std::string convergenceTable(const ConvergenceReport& report) {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof line, "convergence: dt = %s, %s, %s s", fmt(report.dt[0]).c_str(),
                fmt(report.dt[1]).c_str(), fmt(report.dt[2]).c_str());
  out += line;
  for (int r = 1; r < 3; ++r)
    if (report.runs[r].status != RunStatus::kFinished)
      out += std::string("; the dt = ") + fmt(report.dt[r]) + " s run DIVERGED: " + report.runs[r].message;
  out += "\n";
  for (int m = 0; m < kConvergenceMetricCount; ++m) {
    std::snprintf(line, sizeof line, "\n%-6s %11s %11s %11s %11s %7s %11s  converged (%g%%)\n", kConvergenceMetrics[m],
                  "dt", "dt/2", "dt/4", "rel.change", "order", "error est.", 100.0 * report.tolerance);
    out += line;
    for (std::size_t i = 0; i < report.entries[m].size(); ++i) {
      const ConvergenceEntry& e = report.entries[m][i];
      std::snprintf(line, sizeof line, "%-6s %11s %11s %11s %11s %7s %11s  %s\n", report.coordinate_names[i].c_str(),
                    fmt(report.value(0, m, i)).c_str(), fmt(report.value(1, m, i)).c_str(),
                    fmt(report.value(2, m, i)).c_str(), fmt(e.relative_change).c_str(), fmt(e.order).c_str(),
                    fmt(e.error_estimate).c_str(), e.converged ? "yes" : "NO");
      out += line;
    }
  }
  return out;
}

}  // namespace amsim::sim
