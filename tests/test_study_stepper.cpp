// The server's sliced study runs against the CLI's whole runs: however small the slices, a
// StudyRunStepper's row is runStudyRun's row, byte for byte (with and without the
// convergence runs, and for a run whose drawn scenario is invalid).
#include "server/study/study_run_stepper.hpp"

#include <gtest/gtest.h>

namespace amsim::study {
namespace {

// Steps a run with a deadline already past: 16 steps per call, thousands of slices.
std::string slicedRow(const StudySpec& spec, std::uint64_t index) {
  StudyRunStepper stepper(spec, index);
  while (!stepper.advanceUntil(StudyRunStepper::Clock::now() - std::chrono::seconds(1))) {
  }
  EXPECT_TRUE(stepper.done());
  return stepper.row();
}

std::string wholeRow(const StudySpec& spec, std::uint64_t index) {
  return resultRow(spec, runPoint(spec, index), runStudyRun(spec, index));
}

TEST(StudyRunStepper, RowsInTinySlicesAreTheWholeRunsRows) {
  const StudySpec spec = parseStudySpec(Json::parse(R"({
    "base": {"preset": "paper", "duration": 0.05},
    "controllers": ["anftsmc", "smc"],
    "random": {"initial.xi[2]": {"dist": "uniform", "low": -0.1, "high": 0.1}},
    "samples": 2, "seed": 5})"));
  for (std::uint64_t i = 0; i < spec.runCount(); ++i) EXPECT_EQ(slicedRow(spec, i), wholeRow(spec, i)) << "run " << i;
}

TEST(StudyRunStepper, ConvergenceRowsInTinySlicesAreTheWholeRunsRows) {
  const StudySpec spec = parseStudySpec(Json::parse(R"({
    "base": {"preset": "paper", "duration": 0.02},
    "grid": {"initial.xi[2]": [0, 0.05]}, "convergence": true})"));
  for (std::uint64_t i = 0; i < spec.runCount(); ++i) EXPECT_EQ(slicedRow(spec, i), wholeRow(spec, i)) << "run " << i;
}

TEST(StudyRunStepper, AnInvalidDrawIsAnInvalidRowAtOnce) {
  // A normal draw of a mass scale can go negative: such runs are rows of status invalid.
  const StudySpec spec = parseStudySpec(Json::parse(R"({
    "base": {"preset": "paper", "duration": 0.02},
    "random": {"uncertainty.M_scale": {"dist": "normal", "mean": 0.1, "std": 1.0}},
    "samples": 12, "seed": 1})"));
  std::size_t invalid = 0;
  for (std::uint64_t i = 0; i < spec.runCount(); ++i) {
    const std::string row = slicedRow(spec, i);
    EXPECT_EQ(row, wholeRow(spec, i)) << "run " << i;
    invalid += row.find(",invalid,") != std::string::npos;
  }
  EXPECT_GT(invalid, 0u);
}

}  // namespace
}  // namespace amsim::study
