#include "sim/simulation.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace amsim::sim {

namespace {

control::DisturbanceObserver makeObserver(const Scenario& s, const VehicleModel& model) {
  const ObserverSettings& o = s.controller.observer;
  if (o.Y) return control::DisturbanceObserver(*o.Y);
  VehicleDynamics d;
  model.evaluate(s.xi0, s.xi_dot0, d);
  return control::DisturbanceObserver(control::DisturbanceObserver::gainForBandwidth(s.nominal.M_scale * d.M, o.bandwidth));
}

const Scenario& validated(const Scenario& s) {
  validateScenario(s);
  return s;
}

VehicleModel vehicleModel(const Scenario& s) {
  if (s.closedForm()) return VehicleModel(Model(s.model));
  return VehicleModel(TreeModel(*s.urdf->tree));
}

}  // namespace

// Into the vectors sized at construction, through views of compile-time size N (kDof for
// the paper's vehicle: fixed-size code, as the 8-coordinate simulation was, and the same
// bits; Eigen::Dynamic for any other): no temporaries of run-time size in a step.
template <int N>
void Simulation::recordSample(bool control_instant) {
  constexpr int kCapacity = N == Eigen::Dynamic ? kMaxCoordinates : N;
  using V = Eigen::Matrix<double, N, 1, 0, kCapacity, 1>;
  using M = Eigen::Matrix<double, N, N, 0, kCapacity, kCapacity>;
  const int n = model_.coordinates();
  const auto view = [n](VecN& v) { return Eigen::Map<V>(v.data(), n); };
  const auto read = [n](const VecN& v) { return Eigen::Map<const V>(v.data(), n); };
  const double t = sample_.t;
  view(sample_.xi) = Eigen::Map<const V>(x_.data(), n);
  view(sample_.xi_dot) = Eigen::Map<const V>(x_.data() + n, n);
  scenario_.reference.at(t, ref_);
  view(sample_.xi_ref) = read(ref_.pos);
  view(sample_.e) = read(sample_.xi) - read(ref_.pos);
  view(sample_.f) = read(disturbance_memo_.at(disturbance_, t));
  if (!control_instant) return;

  control::ControlInput& in = request_;
  view(in.xi) = read(sample_.xi);
  view(in.xi_dot) = read(sample_.xi_dot);
  view(in.ref.pos) = read(ref_.pos);
  view(in.ref.vel) = read(ref_.vel);
  view(in.ref.acc) = read(ref_.acc);
  Eigen::Map<M>(in.nominal.M.data(), n, n) = scenario_.nominal.M_scale * Eigen::Map<const M>(dyn_.M.data(), n, n);
  view(in.nominal.C_xidot) = scenario_.nominal.C_scale * read(dyn_.C_xidot);
  view(in.nominal.G) = scenario_.nominal.G_scale * read(dyn_.G);
}

Simulation::Simulation(const Scenario& scenario)
    : scenario_(validated(scenario)),
      model_(vehicleModel(scenario)),
      names_(sim::coordinateNames(scenario)),
      controller_(scenario.controller.gains, scenario.controller.discretization),
      observer_(makeObserver(scenario, model_)),
      observer_enabled_(scenario.controller.observer.enabled),
      actuators_(scenario.actuators),
      actuators_active_(scenario.actuators.active()),
      disturbance_(scenario.disturbance),
      integrator_(scenario.integrator),
      x_(model_.coordinates()),
      steps_per_control_(scenario.stepsPerControl()),
      external_(scenario.externalControl()) {
  positions(x_) = scenario.xi0;
  velocities(x_) = scenario.xi_dot0;
  observer_.reset(scenario.xi_dot0);
  controller_.reset();
  actuators_.reset();
  // Every per-coordinate vector sized once here: nothing resizes in a step.
  const int n = model_.coordinates();
  for (VecN* v : {&sample_.xi, &sample_.xi_dot, &sample_.xi_ref, &sample_.e, &sample_.u, &sample_.f_hat,
                  &sample_.f, &sample_.s})
    v->setZero(n);
  disturbance_memo_.f.setZero(n);
  for (VecN* v : {&request_.xi, &request_.xi_dot, &request_.ref.pos, &request_.ref.vel, &request_.ref.acc,
                  &request_.nominal.C_xidot, &request_.nominal.G})
    v->setZero(n);
  request_.nominal.M.setIdentity(n, n);
  sample_.step = 0;
  sample_.t = 0.0;
  model_.computeTerms(scenario.xi0, scenario.xi_dot0, terms_);
  model_.dynamics(terms_, dyn_);
  sampleNow(true);
  checkDivergence();
}

void Simulation::sampleNow(bool control_instant) {
  if (model_.coordinates() == kDof) recordSample<kDof>(control_instant);
  else recordSample<Eigen::Dynamic>(control_instant);
  if (!control_instant) return;  // zero-order hold: u, f_hat, s, c_hat stay as they were
  if (external_) {
    awaiting_control_ = true;  // applyControl() finishes the sample
    return;
  }
  const control::ControlOutput out = controller_.update(request_, controlPeriod());
  sample_.s = out.s;
  sample_.c_hat = out.c_hat;
  finishControl(out.tau);
}

void Simulation::finishControl(const VecN& tau) {
  // The observer is fed the input the plant receives (the actuators' output), so a
  // saturated or lagging input is not mistaken for a disturbance.
  const double Ts = controlPeriod();
  if (observer_enabled_) {
    const VecN& xi_dot = request_.xi_dot;
    sample_.f_hat = observer_.estimate(xi_dot);
    sample_.u = tau - sample_.f_hat;
    if (actuators_active_) sample_.u = actuators_.apply(sample_.u, Ts);
    // M0^-1 by the model's structured solve at this state (M0 = M_scale M, terms_ is
    // the model at the sample) rather than a dense Cholesky of M0.
    const double inv_M_scale = 1.0 / scenario_.nominal.M_scale;
    observer_.update(xi_dot, request_.nominal, sample_.u, Ts, [&](const VecN& rhs, VecN& x) {
      model_.solveInertia(terms_, rhs, x);
      x *= inv_M_scale;
    });
  } else {
    sample_.u = actuators_active_ ? actuators_.apply(tau, Ts) : tau;
  }
}

bool Simulation::applyControl(const VecN& u_external) {
  if (!awaiting_control_) throw std::logic_error("Simulation::applyControl without a pending control instant");
  awaiting_control_ = false;
  finishControl(u_external);
  return checkDivergence();
}

bool Simulation::advance() {
  if (awaiting_control_) throw std::logic_error("Simulation::advance while a control instant awaits its command");
  if (diverged()) return false;
  applied_gains_ = applied_disturbance_ = false;
  const double dt = scenario_.dt;
  const double t = sample_.t;
  {
    PlantSystem system{model_, disturbance_, sample_.u, &disturbance_memo_};
    // RK4's first stage is at the current state, whose terms are already known, and at
    // the sample's time, whose disturbance sampleNow() recorded.
    PlantState dxdt(model_.coordinates());
    VecN xi_ddot;
    model_.forwardDynamics(terms_, sample_.u + sample_.f, xi_ddot);
    positions(dxdt) = velocities(x_);
    velocities(dxdt) = xi_ddot;
    if (!integrator_.advance(system, x_, dxdt, t, dt)) {
      sample_.step += 1;
      sample_.t = static_cast<double>(sample_.step) * dt;
      char msg[200];
      std::snprintf(msg, sizeof msg,
                    "the adaptive integrator could not meet its tolerance within %d sub-steps "
                    "near t = %.6g s (the closed loop is stiff or diverging)",
                    integrator_.lastSubsteps(), t);
      divergence_ = msg;
      return false;
    }
  }
  sample_.step += 1;
  // t from the step count, not a running sum, so long runs do not drift.
  sample_.t = static_cast<double>(sample_.step) * dt;

  if (pending_gains_) {
    controller_.setGains(*pending_gains_);
    pending_gains_.reset();
    applied_gains_ = true;
  }
  if (pending_disturbance_) {
    disturbance_ = *pending_disturbance_;
    disturbance_memo_.forget();
    pending_disturbance_.reset();
    applied_disturbance_ = true;
  }

  // The terms serve the next step's first stage; the full M, C xi_dot, G are formed only
  // where the controller needs its nominal model.
  const bool control_instant = sample_.step % static_cast<std::uint64_t>(steps_per_control_) == 0;
  model_.computeTerms(positions(x_), velocities(x_), terms_);
  if (control_instant) model_.dynamics(terms_, dyn_);
  sampleNow(control_instant);
  return checkDivergence();
}

bool Simulation::checkDivergence() {
  const double limit = scenario_.divergence.max_abs_state;
  // Controls of order 1e5 at the first instants are legitimate; only a non-finite one is not.
  auto check = [&](const VecN& v, const char* what, bool bounded) {
    for (int i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i]) || (bounded && std::abs(v[i]) > limit)) {
        char msg[256];
        std::snprintf(msg, sizeof msg,
                      "%s of %s is %.6g at t = %.6g s (limit divergence.max_abs_state = %.6g); "
                      "try a smaller dt (e.g. %.3g s) or integrator.type = \"dopri5\"",
                      what, names_[i].c_str(), v[i], sample_.t, limit, scenario_.dt / 10.0);
        divergence_ = msg;
        return false;
      }
    }
    return true;
  };
  return check(sample_.xi, "position", true) && check(sample_.xi_dot, "velocity", true) &&
         check(sample_.u, "control input", false);
}

}  // namespace amsim::sim
