// Runs a scenario to its end (or to divergence) in the calling thread: the batch path
// used by the CLI, the benchmarks and the tests.
#pragma once

#include "sim/metrics.hpp"
#include "sim/sample.hpp"
#include "sim/scenario.hpp"

#include <cstdint>
#include <functional>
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

// Throws an Error (kInvalidInput) when the scenario is invalid or runs until stopped (no duration).
RunResult runScenario(const Scenario& scenario, const RunCallbacks& callbacks = {});

}  // namespace amsim::sim
