// Runs a scenario to its end (or to divergence) in the calling thread: the batch path
// used by the CLI, the benchmarks and the tests.
#pragma once

#include "sim/metrics.hpp"
#include "sim/sample.hpp"
#include "sim/scenario.hpp"

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace amsim::sim {

enum class RunStatus { kFinished, kDiverged };

struct RunResult {
  RunStatus status = RunStatus::kFinished;
  std::string message;  // why it diverged; empty when finished
  double t_end = 0.0;
  std::uint64_t steps = 0;
  MetricsSummary metrics;
};

struct RunCallbacks {
  std::function<void(const Sample&)> on_sample;                   // every sample, t = 0 first
  std::function<void(double fraction_done)> on_progress;          // now and then
};

// A batch run advanced step by step, so that a caller can spread it over time slices
// (the server's study runs) and still get exactly what runScenario gives: runScenario is
// this class driven to the end. The scenario must outlive it.
class ScenarioRun {
 public:
  // Throws an Error (kInvalidInput) when the scenario is invalid or runs until stopped
  // (no duration) or needs an external controller. Records the t = 0 sample.
  explicit ScenarioRun(const Scenario& scenario, RunCallbacks callbacks = {});
  ScenarioRun(Scenario&&, RunCallbacks = {}) = delete;  // it keeps a reference
  ~ScenarioRun();
  ScenarioRun(const ScenarioRun&) = delete;
  ScenarioRun& operator=(const ScenarioRun&) = delete;

  // Advances one step; false once the run has reached its duration or diverged.
  bool step();
  bool done() const;
  std::uint64_t steps() const;
  std::uint64_t totalSteps() const { return total_; }
  // The result so far (the final one once done()).
  RunResult result() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
  RunCallbacks callbacks_;
  std::uint64_t total_ = 0;
  std::uint64_t progress_every_ = 1;
};

// Throws an Error (kInvalidInput) when the scenario is invalid or runs until stopped (no duration).
RunResult runScenario(const Scenario& scenario, const RunCallbacks& callbacks = {});

}  // namespace amsim::sim
