// The discretization check: the Richardson arithmetic on known sequences, the three runs
// (the dt-run is the plain run, bit for bit), a scenario known to be converged reported
// converged, the interactive paper preset reported not converged where its step is too
// coarse (q2, x, phi), and the implicit discretization at that step first-order convergent
// and stable to rounding.
#include "server/io/result_json.hpp"
#include "server/io/scenario_json.hpp"
#include "sim/convergence.hpp"
#include "sim/core/error.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace amsim::sim {
namespace {

int coordinate(const char* name) {
  for (int i = 0; i < kDof; ++i)
    if (kCoordinateNames[i] == name) return i;
  return -1;
}

TEST(ConvergenceEntry, SecondOrderSequenceGivesOrderTwoAndTheExactError) {
  auto m = [](double h) { return 1.0 + 3.0 * h * h; };  // limit 1, error 3 h^2
  const ConvergenceEntry e = convergenceEntry(m(0.1), m(0.05), m(0.025), 0.01);
  EXPECT_NEAR(e.order, 2.0, 1e-9);
  EXPECT_NEAR(e.error_estimate, 0.03, 1e-12);  // m(0.1) - 1
  EXPECT_NEAR(e.relative_change, std::abs(m(0.05) - m(0.1)) / m(0.05), 1e-15);
  EXPECT_FALSE(e.converged);  // 3% > 1%
  EXPECT_TRUE(convergenceEntry(m(0.01), m(0.005), m(0.0025), 0.01).converged);  // 0.03%
}

TEST(ConvergenceEntry, ExactAgreementIsConvergedAndGrowingChangesAreNot) {
  const ConvergenceEntry same = convergenceEntry(0.5, 0.5, 0.5, 0.01);
  EXPECT_TRUE(same.converged);
  EXPECT_EQ(same.error_estimate, 0.0);
  EXPECT_TRUE(std::isnan(same.order));

  const ConvergenceEntry growing = convergenceEntry(1.0, 1.001, 1.01, 0.01);  // not asymptotic
  EXPECT_LT(growing.order, 0.0);
  EXPECT_TRUE(std::isnan(growing.error_estimate));
  EXPECT_FALSE(growing.converged);

  const ConvergenceEntry finer_agree = convergenceEntry(1.002, 1.0, 1.0, 0.01);
  EXPECT_NEAR(finer_agree.error_estimate, 0.002, 1e-15);  // the finer pair is the limit
  EXPECT_TRUE(finer_agree.converged);

  EXPECT_FALSE(convergenceEntry(NAN, 1.0, 1.0, 0.01).converged);
}

TEST(Convergence, RunsHalveTheStepAndTheFirstRunIsThePlainRun) {
  sim::Scenario s = io::presetScenario("paper");
  s.duration = 0.02;
  const ConvergenceReport report = checkConvergence(s);
  EXPECT_EQ(report.dt[0], 1e-4);
  EXPECT_EQ(report.dt[1], 5e-5);
  EXPECT_EQ(report.dt[2], 2.5e-5);
  EXPECT_EQ(report.runs[0].steps, 200u);
  EXPECT_EQ(report.runs[1].steps, 400u);
  EXPECT_EQ(report.runs[2].steps, 800u);
  const sim::RunResult plain = sim::runScenario(s);
  for (int i = 0; i < kDof; ++i) {
    EXPECT_EQ(std::memcmp(&plain.metrics.coordinates[i], &report.runs[0].metrics.coordinates[i],
                          sizeof(sim::CoordinateMetrics)),
              0);
  }
  const nlohmann::json j = io::convergenceToJson(report);
  for (const char* metric : kConvergenceMetrics) {
    ASSERT_TRUE(j.contains(metric)) << metric;
    ASSERT_EQ(j[metric].size(), 8u) << metric;
    for (const char* key : {"relative_change", "order", "error_estimate", "converged"})
      EXPECT_TRUE(j[metric]["q2"].contains(key)) << metric << "." << key;
  }
}

// A smooth closed loop: SMC without its switching term (a computed-torque PD law) on the
// paper vehicle with 0.15 m links, starting on the reference. The sampled law makes the loop
// first order in dt; at 2e-4 s every RMS and peak error is within 1% of its limit.
TEST(Convergence, ASmoothLoopIsReportedConverged) {
  sim::Scenario s = io::scenarioFromJson(nlohmann::json::parse(R"({
    "preset": "paper-l015", "duration": 1, "dt": 0.0002,
    "controller": {"type": "smc", "gains": {"eps": 0}},
    "initial": {"xi": [0, 1, 6, 0, 0.1, 1, 0.5, 0.5]}})"));
  const ConvergenceReport report = checkConvergence(s);
  for (int m = 0; m < 2; ++m)  // rms and max_abs
    for (int i = 0; i < kDof; ++i)
      EXPECT_TRUE(report.entries[m][i].converged)
          << kConvergenceMetrics[m] << " " << kCoordinateNames[i] << ": " << report.value(0, m, i) << " "
          << report.value(1, m, i) << " " << report.value(2, m, i);
}

TEST(Convergence, ThePaperPresetStepIsNotConvergedOnQ2XAndPhi) {
  sim::Scenario s = io::presetScenario("paper");
  s.duration = 0.5;
  const ConvergenceReport report = checkConvergence(s);
  for (const char* c : {"q2", "x", "phi"})
    EXPECT_FALSE(report.entries[0][coordinate(c)].converged)
        << c << ": " << report.value(0, 0, coordinate(c)) << " " << report.value(1, 0, coordinate(c)) << " "
        << report.value(2, 0, coordinate(c));
  EXPECT_FALSE(report.converged());
}

// The implicit discretization at the same step (docs/model.md): the loop is in the
// asymptotic range, every RMS above 1e-4 changing at first order in dt (observed order
// near 1, a defined error estimate), where the explicit law's observed orders are erratic
// (negative on most coordinates).
TEST(Convergence, TheImplicitPaperPresetConvergesAtFirstOrderFromTheInteractiveStep) {
  sim::Scenario s = io::presetScenario("paper-implicit");
  s.duration = 0.5;
  const ConvergenceReport report = checkConvergence(s);
  int checked = 0;
  for (int i = 0; i < kDof; ++i) {
    if (!(report.value(0, 0, i) > 1e-4)) continue;
    ++checked;
    const ConvergenceEntry& e = report.entries[0][i];
    EXPECT_GT(e.order, 0.8) << kCoordinateNames[i];
    EXPECT_LT(e.order, 1.25) << kCoordinateNames[i];
    EXPECT_TRUE(std::isfinite(e.error_estimate)) << kCoordinateNames[i];
  }
  EXPECT_GE(checked, 7);
  sim::Scenario explicit_law = io::presetScenario("paper");
  explicit_law.duration = 0.5;
  const ConvergenceReport erratic = checkConvergence(explicit_law);
  int not_first_order = 0;
  for (int i = 0; i < kDof; ++i) not_first_order += !(erratic.entries[0][i].order > 0.8);
  EXPECT_GE(not_first_order, 4);
}

// The implicit law is not sensitive to rounding: moving q2(0) by 1e-15 rad moves no RMS by
// more than 1e-9 (relative), where the explicit law's move by percent.
TEST(Convergence, TheImplicitPaperPresetIsStableToARoundingPerturbation) {
  auto spread = [](const char* preset) {
    sim::Scenario s = io::presetScenario(preset);
    s.duration = 0.5;
    const sim::RunResult a = sim::runScenario(s);
    s.xi0[7] = 1e-15;
    const sim::RunResult b = sim::runScenario(s);
    double worst = 0.0;
    for (int i = 0; i < kDof; ++i) {
      const double ra = a.metrics.coordinates[i].rms, rb = b.metrics.coordinates[i].rms;
      worst = std::max(worst, std::abs(rb - ra) / ra);
    }
    return worst;
  };
  EXPECT_LT(spread("paper-implicit"), 1e-9);
  EXPECT_GT(spread("paper"), 1e-3);
}

TEST(Convergence, AScenarioThatCannotRunAtTheFinerStepsIsRejected) {
  sim::Scenario s = io::presetScenario("paper");
  s.duration = 0.1;
  s.dt = 1e-3;
  s.controller.sample_period = 1e-3;  // fine at dt, dt/2 and dt/4: kept as it is
  EXPECT_NO_THROW(validateForConvergence(s));
  s.duration = std::numeric_limits<double>::infinity();
  try {
    validateForConvergence(s);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.path(), "duration");
  }
}

}  // namespace
}  // namespace amsim::sim
