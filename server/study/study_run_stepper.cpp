#include "server/study/study_run_stepper.hpp"

#include "server/io/scenario_json.hpp"

namespace amsim::study {

namespace {
// Steps between two looks at the clock: a step takes microseconds, a slice about 500 us.
constexpr unsigned kStepsPerClockCheck = 16;
}  // namespace

StudyRunStepper::StudyRunStepper(const StudySpec& spec, std::uint64_t index)
    : spec_(spec), point_(runPoint(spec, index)) {
  try {
    scenario_ = std::make_unique<sim::Scenario>(io::scenarioFromJson(runDocument(spec_, point_)));
    if (spec_.convergence) {
      sim::validateForConvergence(*scenario_);
      scenarios_ = std::make_unique<std::array<sim::Scenario, 3>>(sim::convergenceScenarios(*scenario_));
      count_ = 3;
      run_ = std::make_unique<sim::ScenarioRun>((*scenarios_)[0]);
    } else {
      run_ = std::make_unique<sim::ScenarioRun>(*scenario_);
    }
  } catch (const Error& e) {
    outcome_.invalid_reason = invalidReason(e);
    run_.reset();
    done_ = true;
  }
}

StudyRunStepper::~StudyRunStepper() = default;

bool StudyRunStepper::advanceUntil(Clock::time_point deadline) {
  unsigned steps = 0;
  while (!done_) {
    if (!run_->step()) {
      results_[current_] = run_->result();
      run_.reset();
      if (++current_ == count_) {
        finish();
        break;
      }
      run_ = std::make_unique<sim::ScenarioRun>((*scenarios_)[current_]);
    }
    if (++steps % kStepsPerClockCheck == 0 && Clock::now() >= deadline) break;
  }
  return done_;
}

void StudyRunStepper::finish() {
  done_ = true;
  if (!spec_.convergence) {
    outcome_.result = results_[0];
    return;
  }
  const sim::ConvergenceReport report = sim::convergenceReport(*scenario_, results_);
  outcome_.result = report.runs[0];
  applyConvergence(report, outcome_);
}

std::string StudyRunStepper::row() const { return resultRow(spec_, point_, outcome_); }

}  // namespace amsim::study
