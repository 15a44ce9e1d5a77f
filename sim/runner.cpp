#include "sim/runner.hpp"

#include "sim/core/error.hpp"
#include "sim/simulation.hpp"

#include <cmath>

namespace amsim::sim {

namespace {

const Scenario& checkedForBatch(const Scenario& scenario) {
  if (!std::isfinite(scenario.duration))
    throw rangeError("duration", "a batch run needs a finite duration");
  if (scenario.externalControl())
    throw fieldError("controller.type",
                     "controller.type \"external\" needs a controller in the loop: run it on the server "
                     "(amsim serve) and attach one (amsim controller)",
                     "external_needs_server");
  return scenario;
}

}  // namespace

struct ScenarioRun::State {
  explicit State(const Scenario& scenario)
      : sim(checkedForBatch(scenario)), metrics(scenario.metrics, scenario.actuators.limits) {}
  Simulation sim;
  MetricsAccumulator metrics;
  bool stopped = false;  // reached the duration, or diverged
};

ScenarioRun::ScenarioRun(const Scenario& scenario, RunCallbacks callbacks)
    : state_(std::make_unique<State>(scenario)),
      callbacks_(std::move(callbacks)),
      total_(scenario.totalSteps()),
      progress_every_(total_ / 100 + 1) {
  const Sample& s = state_->sim.sample();
  state_->metrics.add(s);
  if (callbacks_.on_sample) callbacks_.on_sample(s);
  state_->stopped = state_->sim.steps() >= total_;
}

ScenarioRun::~ScenarioRun() = default;

bool ScenarioRun::step() {
  State& st = *state_;
  if (st.stopped) return false;
  if (!st.sim.advance()) {
    st.stopped = true;
    return false;
  }
  const Sample& s = st.sim.sample();
  st.metrics.add(s);
  if (callbacks_.on_sample) callbacks_.on_sample(s);
  if (callbacks_.on_progress && st.sim.steps() % progress_every_ == 0)
    callbacks_.on_progress(static_cast<double>(st.sim.steps()) / static_cast<double>(total_));
  if (st.sim.steps() >= total_) st.stopped = true;
  return !st.stopped;
}

bool ScenarioRun::done() const { return state_->stopped; }

std::uint64_t ScenarioRun::steps() const { return state_->sim.steps(); }

RunResult ScenarioRun::result() const {
  const Simulation& sim = state_->sim;
  RunResult result;
  if (sim.diverged()) {
    result.status = RunStatus::kDiverged;
    result.message = sim.divergenceReason();
  }
  result.t_end = sim.time();
  result.steps = sim.steps();
  result.metrics = state_->metrics.summary();
  return result;
}

RunResult runScenario(const Scenario& scenario, const RunCallbacks& callbacks) {
  ScenarioRun run(scenario, callbacks);
  while (run.step()) {
  }
  return run.result();
}

}  // namespace amsim::sim
