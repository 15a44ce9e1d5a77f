// One closed-loop run: the plant, the controller and the observer, advanced one sample
// interval at a time, for a vehicle of any coordinate count (the scenario's: the closed
// form for the paper's vehicle, the rigid-body tree for a URDF's). The scenario is read-only and must outlive the simulation; all
// that changes lives here, sized at construction, so advance() never allocates.
//
// Per interval [t_k, t_k+1]: integrate the plant with the held control u_k; then apply
// any queued command (gains, disturbance), so it takes effect at t_k+1; then, at a
// control instant, evaluate the reference and the nominal model, run the law and the
// observer, and record sample k+1.
#pragma once

#include "control/controller.hpp"
#include "control/observer.hpp"
#include "sim/actuators.hpp"
#include "sim/integrator.hpp"
#include "sim/sample.hpp"
#include "sim/scenario.hpp"
#include "sim/vehicle_model.hpp"

#include <optional>
#include <string>
#include <vector>

namespace amsim::sim {

class Simulation {
 public:
  // Throws an Error (kInvalidInput) when the scenario is invalid.
  explicit Simulation(const Scenario& scenario);
  Simulation(Scenario&&) = delete;  // it keeps a reference: a temporary would dangle

  const Scenario& scenario() const { return scenario_; }
  const VehicleModel& model() const { return model_; }
  int coordinates() const { return model_.coordinates(); }
  const std::vector<std::string>& coordinateNames() const { return names_; }
  const Sample& sample() const { return sample_; }
  double time() const { return sample_.t; }
  std::uint64_t steps() const { return sample_.step; }

  // True once the state became non-finite or absurd; advance() then does nothing.
  bool diverged() const { return !divergence_.empty(); }
  const std::string& divergenceReason() const { return divergence_; }

  // Advances one dt. Returns false (and sets divergenceReason) when the run diverged.
  bool advance();

  // Changes applied at the start of the next sample (see the header comment). Callers
  // validate first (Controller's rules); a later call before the next advance() wins.
  void queueGains(const control::ControllerGains& gains) { pending_gains_ = gains; }
  void queueDisturbance(const Disturbance& disturbance) { pending_disturbance_ = disturbance; }
  // What the last advance() applied.
  bool appliedGains() const { return applied_gains_; }
  bool appliedDisturbance() const { return applied_disturbance_; }

  // The gains and disturbance in force, and those that will be after queued changes.
  control::ControllerGains gains() const { return controller_.gains(); }
  const Disturbance& disturbance() const { return disturbance_; }
  control::ControllerGains gainsAfterQueued() const {
    return pending_gains_ ? *pending_gains_ : controller_.gains();
  }
  const Disturbance& disturbanceAfterQueued() const {
    return pending_disturbance_ ? *pending_disturbance_ : disturbance_;
  }

  const control::DisturbanceObserver& observer() const { return observer_; }

  // External mode (scenario.controller.external): at each control instant, advance() (and
  // the constructor, for instant 0) stops short of the control: the state of the new
  // sample is set, the request is ready and awaitingControl() is true. The caller gets u
  // from outside and hands it to applyControl(), which finishes the sample (observer on
  // top when enabled: u = u_ext - f_hat); advance() must not be called in between.
  bool externalControl() const { return external_; }
  bool awaitingControl() const { return awaiting_control_; }
  // What the controller is given at the awaited instant (seq = sample().step).
  const control::ControlInput& controlRequest() const { return request_; }
  double controlPeriod() const { return steps_per_control_ * scenario_.dt; }
  // Returns false (and sets divergenceReason) when the resulting u is not finite.
  bool applyControl(const VecN& u_external);

 private:
  void sampleNow(bool control_instant);
  template <int N>
  void recordSample(bool control_instant);  // sampleNow's state, reference and request
  bool checkDivergence();
  void finishControl(const VecN& tau);

  const Scenario& scenario_;
  VehicleModel model_;
  std::vector<std::string> names_;
  control::Controller controller_;
  control::DisturbanceObserver observer_;
  bool observer_enabled_;
  Actuators actuators_;
  bool actuators_active_;
  Disturbance disturbance_;
  DisturbanceMemo disturbance_memo_;  // f at the last time evaluated (see plant.hpp)
  PlantIntegrator integrator_;
  PlantState x_{};
  VehicleTerms terms_{};  // the model at the current state (the closed form's M factored there:
                          // the observer's and the next first stage's solves)
  VehicleDynamics dyn_{};  // true M, C xi_dot, G at the last control instant
  Sample sample_;
  int steps_per_control_;
  std::optional<control::ControllerGains> pending_gains_;
  std::optional<Disturbance> pending_disturbance_;
  bool applied_gains_ = false;
  bool applied_disturbance_ = false;
  std::string divergence_;
  bool external_;
  bool awaiting_control_ = false;
  control::ControlInput request_{};
  ReferencePoint ref_{};  // the reference at the sample being recorded
};

}  // namespace amsim::sim
