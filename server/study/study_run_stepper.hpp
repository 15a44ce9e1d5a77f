// One study run advanced in time slices: the server's way of computing a row without
// holding a simulation worker for a whole run (real-time sessions share the workers).
// It drives the same sim::ScenarioRun steps as runStudyRun (and, with the spec's
// convergence option, the dt/2 and dt/4 runs one after the other instead of in threads),
// so its row is the CLI's row byte for byte.
#pragma once

#include "server/study/study_table.hpp"

#include <array>
#include <chrono>
#include <memory>

namespace amsim::study {

class StudyRunStepper {
 public:
  using Clock = std::chrono::steady_clock;

  // Never throws for a bad run: a scenario the run's values make invalid gives an invalid
  // row at once. The spec must outlive the stepper.
  StudyRunStepper(const StudySpec& spec, std::uint64_t index);
  ~StudyRunStepper();
  StudyRunStepper(const StudyRunStepper&) = delete;
  StudyRunStepper& operator=(const StudyRunStepper&) = delete;

  // Steps until the run is complete or `deadline` has passed (checked every few steps);
  // true once the row is ready.
  bool advanceUntil(Clock::time_point deadline);
  bool done() const { return done_; }
  const RunPoint& point() const { return point_; }
  // The row's outcome, once done().
  const RunOutcome& outcome() const { return outcome_; }
  // The row's text (resultRow), once done().
  std::string row() const;

 private:
  void finish();

  const StudySpec& spec_;
  RunPoint point_;
  RunOutcome outcome_;
  bool done_ = false;
  // The scenarios being run: one, or dt, dt/2, dt/4 with convergence. They are heap
  // allocated so the runs' references stay put.
  std::unique_ptr<sim::Scenario> scenario_;
  std::unique_ptr<std::array<sim::Scenario, 3>> scenarios_;
  int current_ = 0;  // which of the scenarios is being run
  int count_ = 1;
  std::unique_ptr<sim::ScenarioRun> run_;
  std::array<sim::RunResult, 3> results_;
};

}  // namespace amsim::study
