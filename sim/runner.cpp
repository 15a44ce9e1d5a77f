#include "sim/runner.hpp"

#include "sim/core/error.hpp"
#include "sim/simulation.hpp"

#include <cmath>

namespace amsim::sim {

RunResult runScenario(const Scenario& scenario, const RunCallbacks& callbacks) {
  if (!std::isfinite(scenario.duration))
    throw rangeError("duration", "a batch run needs a finite duration");
  if (scenario.externalControl())
    throw fieldError("controller.type",
                     "controller.type \"external\" needs a controller in the loop: run it on the server "
                     "(amsim serve) and attach one (amsim controller)",
                     "external_needs_server");
  Simulation sim(scenario);
  MetricsAccumulator metrics(scenario.metrics, scenario.actuators.limits);
  const std::uint64_t total = scenario.totalSteps();
  const std::uint64_t progress_every = total / 100 + 1;

  auto record = [&](const Sample& s) {
    metrics.add(s);
    if (callbacks.on_sample) callbacks.on_sample(s);
  };
  record(sim.sample());
  RunResult result;
  while (sim.steps() < total) {
    if (!sim.advance()) break;
    record(sim.sample());
    if (callbacks.on_progress && sim.steps() % progress_every == 0)
      callbacks.on_progress(static_cast<double>(sim.steps()) / static_cast<double>(total));
  }
  if (sim.diverged()) {
    result.status = RunStatus::kDiverged;
    result.message = sim.divergenceReason();
  }
  result.t_end = sim.time();
  result.steps = sim.steps();
  result.metrics = metrics.summary();
  return result;
}

}  // namespace amsim::sim
