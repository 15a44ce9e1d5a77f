// Everything that defines a run, as plain values. Built and validated once (from JSON or
// code), then shared read-only by every session that runs it.
#pragma once

#include "control/controller.hpp"
#include "sim/actuators.hpp"
#include "sim/disturbance.hpp"
#include "sim/external_control.hpp"
#include "sim/model_params.hpp"
#include "sim/reference.hpp"

#include <optional>
#include <string>
#include <string_view>

namespace amsim::sim {

enum class IntegratorType { kRk4, kDopri5 };

struct IntegratorSettings {
  IntegratorType type = IntegratorType::kRk4;
  // Dormand-Prince only: error tolerances per step and a cap on sub-steps per dt.
  double rtol = 1e-8;
  double atol = 1e-10;
  int max_substeps = 100000;
};

struct ObserverSettings {
  bool enabled = true;
  double bandwidth = 20.0;  // rad/s; sets Y = bandwidth diag(M0(xi_0)) unless Y is given
  std::optional<Vec8> Y;
};

struct ControllerSettings {
  // The built-in law's gains; unused (and left at their defaults) for an external law.
  control::ControllerGains gains = control::Anftsmc::Gains{};
  std::optional<ExternalControlSettings> external;  // set: the law runs outside
  ObserverSettings observer;
  double sample_period = 0.0;  // s; 0 means every integration step (zero-order hold)
  // How the built-in law samples its reaching term (control::Discretization); explicit is
  // the paper's law.
  control::Discretization discretization = control::Discretization::kExplicit;
};

struct MetricsSettings {
  double chattering_window_start = 1.0;  // s; total variation of u is counted after this
  Vec8 settling_tolerance = Vec8::Constant(0.02);  // |e| band for settling time
};

struct DivergenceSettings {
  double max_abs_state = 1e6;  // any |xi_i| or |xi_dot_i| beyond this ends the run
};

struct Scenario {
  std::string name = "custom";
  std::string description;
  ModelParams model;
  NominalScales nominal;
  Reference reference = paperReference();
  Disturbance disturbance = paperDisturbance();
  Vec8 xi0 = Vec8::Zero();
  Vec8 xi_dot0 = Vec8::Zero();
  double duration = 10.0;  // s; infinity runs until stopped
  double dt = 1e-4;        // s; integration step and sample spacing
  IntegratorSettings integrator;
  ControllerSettings controller;
  ActuatorSettings actuators;  // between the law's output and the plant
  MetricsSettings metrics;
  DivergenceSettings divergence;

  control::ControllerType controllerType() const { return control::gainsType(controller.gains); }
  bool externalControl() const { return controller.external.has_value(); }
  // "external" or the built-in law's name.
  std::string_view controllerName() const {
    return externalControl() ? std::string_view("external") : control::controllerName(controllerType());
  }
  // Integration steps per controller sample (>= 1).
  int stepsPerControl() const;
  // Steps to reach `duration` (0 when it runs until stopped).
  std::uint64_t totalSteps() const;
};

// Checks every value's range and consistency; throws an Error with the field's path.
void validateScenario(const Scenario& scenario);

}  // namespace amsim::sim
