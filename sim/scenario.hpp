// Everything that defines a run, as plain values. Built and validated once (from JSON or
// code), then shared read-only by every session that runs it.
#pragma once

#include "control/controller.hpp"
#include "sim/actuators.hpp"
#include "sim/disturbance.hpp"
#include "sim/external_control.hpp"
#include "sim/model_params.hpp"
#include "sim/reference.hpp"
#include "sim/rigid_body_tree.hpp"

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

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
  std::optional<VecN> Y;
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
  VecN settling_tolerance = VecN::Constant(kDof, 0.02);  // |e| band for settling time, per coordinate
};

struct DivergenceSettings {
  double max_abs_state = 1e6;  // any |xi_i| or |xi_dot_i| beyond this ends the run
};

// A vehicle read from a URDF (the scenario fields model.urdf, model.urdf_text): the tree,
// and where it came from so that the scenario is written back as it was given. Reading
// files and XML is server/io's (scenarioFromJson); sim only holds the result.
struct UrdfVehicle {
  std::string path;  // model.urdf as resolved (a file), or "" when the text was given
  std::string text;  // model.urdf_text, or "" when a path was given
  std::shared_ptr<const RigidBodyTree> tree;  // as loaded (fixed joints not merged), never null
  // The tree is the closed form's vehicle (paramsFromTree): Scenario::model then holds its
  // parameters, and the 8-coordinate simulation runs it as it runs those.
  bool closed_form = false;

  // "model.urdf" or "model.urdf_text": the field errors about this vehicle name.
  std::string field() const { return path.empty() ? "model.urdf_text" : "model.urdf"; }
  int armCoordinates() const;
};

struct Scenario {
  std::string name = "custom";
  std::string description;
  // The closed-form model's vehicle. With `urdf` set: the URDF's when it is that layout
  // (urdf->closed_form), else the paper's defaults with the scenario's gravity, unused (the
  // rigid-body tree runs the vehicle).
  ModelParams model;
  std::optional<UrdfVehicle> urdf;
  NominalScales nominal;
  Reference reference = paperReference();
  Disturbance disturbance = paperDisturbance();
  // Every per-coordinate vector of the scenario (these, the reference, the disturbance, the
  // gains, the actuators, the tolerances) has coordinates() entries.
  VecN xi0 = VecN::Zero(kDof);
  VecN xi_dot0 = VecN::Zero(kDof);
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
  // The vehicle's coordinate count, 6 + n: 8 for the closed form's vehicle.
  int coordinates() const;
  // True when the closed form (sim::Model) runs the vehicle; else the rigid-body tree.
  bool closedForm() const { return !urdf || urdf->closed_form; }

  // Integration steps per controller sample (>= 1).
  int stepsPerControl() const;
  // Steps to reach `duration` (0 when it runs until stopped).
  std::uint64_t totalSteps() const;
};

// Checks every value's range and consistency; throws an Error with the field's path. A
// URDF vehicle's tree must be one sim::TreeModel takes (path urdf->field()).
void validateScenario(const Scenario& scenario);

// The coordinates' names: x, y, z, phi, theta, psi, then q1, q2 for the closed form's
// vehicle or the URDF's joint names.
std::vector<std::string> coordinateNames(const Scenario& scenario);
// Per coordinate: true for a length (x, y, z and prismatic joints: m, N), false for an
// angle (rad, N m).
std::vector<bool> linearCoordinates(const Scenario& scenario);

// Every per-coordinate setting that still has the paper's 8 entries (the defaults) resized
// to the vehicle's coordinates: the reference and disturbance by their paper rules
// (paperReference, paperDisturbance: arm coordinates hold 0.5 and take the same sine), the
// gains by control::gainsForCoordinates, the initial state with zeros, actuators without
// limits, the settling tolerance with the last arm coordinate's. For a scenario whose
// vehicle came after its defaults (a URDF read from JSON).
void resizeDefaultsToVehicle(Scenario& scenario);

}  // namespace amsim::sim
