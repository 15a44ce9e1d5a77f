#include "sim/scenario.hpp"

#include "sim/core/error.hpp"
#include "sim/model.hpp"
#include "sim/tree_model.hpp"

#include <cmath>
#include <string>

namespace amsim::sim {

namespace {

// 2^53: every step count up to it is exact in a double.
constexpr double kMaxSteps = 9007199254740992.0;
// stepsPerControl() is an int.
constexpr double kMaxStepsPerControl = 1e9;

std::string str(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void requirePositiveFinite(const std::string& field, double v) {
  if (!std::isfinite(v) || !(v > 0.0))
    throw rangeError(field, field + " must be a finite number > 0, got " + str(v));
}

void requireFinite(const std::string& field, double v) {
  if (!std::isfinite(v)) throw rangeError(field, field + " must be finite, got " + str(v));
}

const char* kCoordFieldSuffix(int i) { return kCoordinateNames[i].data(); }

}  // namespace

int UrdfVehicle::armCoordinates() const { return tree ? movingJointCount(*tree) : 0; }

void requireClosedFormModel(const Scenario& s, std::string_view by) {
  if (!s.urdf || s.urdf->closed_form) return;
  const std::string field = s.urdf->field();
  const int n = s.urdf->armCoordinates();
  std::string vehicle = "a vehicle with " + std::to_string(n) + " arm coordinate" + (n == 1 ? "" : "s");
  if (n == 2) {
    std::string why;
    paramsFromTree(*s.urdf->tree, &why);
    vehicle += " in another layout than the paper's (" + why + ")";
  }
  throw Error(ErrorKind::kInvalidInput, "unsupported_model",
              field + ": " + vehicle + " is not supported by " + std::string(by) + " yet; amsim model evaluates it", field);
}

int Scenario::stepsPerControl() const {
  if (controller.sample_period <= 0.0) return 1;
  return std::max(1, static_cast<int>(std::llround(controller.sample_period / dt)));
}

std::uint64_t Scenario::totalSteps() const {
  if (!std::isfinite(duration)) return 0;
  return static_cast<std::uint64_t>(std::llround(duration / dt));
}

void validateScenario(const Scenario& s) {
  requirePositiveFinite("dt", s.dt);
  if (std::isnan(s.duration) || !(s.duration > 0.0))
    throw rangeError("duration", "duration must be > 0 (or omitted to run until stopped), got " +
                                      str(s.duration));
  if (std::isfinite(s.duration) && s.duration < s.dt)
    throw rangeError("duration", "duration (" + str(s.duration) + " s) is shorter than dt (" +
                                      str(s.dt) + " s)");
  // A step count must be exact in a double and far from the 64-bit counters' limit, or
  // totalSteps() could not represent it (converting a larger double is undefined).
  if (std::isfinite(s.duration) && !(s.duration / s.dt <= kMaxSteps))
    throw rangeError("duration", "duration / dt = " + str(s.duration / s.dt) + " steps; at most " + str(kMaxSteps) +
                                     " steps can be run (lower duration or raise dt)");

  try {
    Model model(s.model);
  } catch (const Error& e) {
    throw Error(e.kind(), e.code(), std::string("model.") + e.what(), "model." + e.path());
  }
  if (s.urdf) {
    const std::string field = s.urdf->field();
    if (!s.urdf->tree) throw rangeError(field, field + ": no tree was loaded");
    if (s.urdf->path.empty() == s.urdf->text.empty())
      throw rangeError(field, "exactly one of model.urdf and model.urdf_text describes a URDF vehicle");
    try {
      TreeModel tree(*s.urdf->tree);
    } catch (const Error& e) {
      throw Error(e.kind(), e.code(), field + ": " + e.what(), field);
    }
  }

  requirePositiveFinite("uncertainty.M_scale", s.nominal.M_scale);
  if (!std::isfinite(s.nominal.C_scale) || s.nominal.C_scale < 0.0)
    throw rangeError("uncertainty.C_scale", "uncertainty.C_scale must be finite and >= 0");
  if (!std::isfinite(s.nominal.G_scale) || s.nominal.G_scale < 0.0)
    throw rangeError("uncertainty.G_scale", "uncertainty.G_scale must be finite and >= 0");

  for (int i = 0; i < kDof; ++i) {
    requireFinite(std::string("initial.xi.") + kCoordFieldSuffix(i), s.xi0[i]);
    requireFinite(std::string("initial.xi_dot.") + kCoordFieldSuffix(i), s.xi_dot0[i]);
    const ReferenceTerm& r = s.reference.terms[i];
    const std::string ref = std::string("reference.") + kCoordFieldSuffix(i);
    for (double v : {r.value, r.initial, r.final_value, r.time, r.offset, r.amplitude, r.omega,
                     r.phase})
      requireFinite(ref, v);
    if (r.kind == ReferenceTerm::Kind::kSmoothStep) requirePositiveFinite(ref + ".duration", r.duration);
    requirePositiveFinite("metrics.settling_tolerance", s.metrics.settling_tolerance[i]);
  }

  if (s.disturbance.count < 0 || s.disturbance.count > Disturbance::kMaxTerms)
    throw rangeError("disturbance", "disturbance has at most " +
                                         std::to_string(Disturbance::kMaxTerms) + " terms");
  for (int k = 0; k < s.disturbance.count; ++k) {
    const DisturbanceTerm& d = s.disturbance.terms[k];
    const std::string base = "disturbance." + std::to_string(k);
    for (int i = 0; i < kDof; ++i) {
      requireFinite(base + ".amplitude", d.amplitude[i]);
      requireFinite(base + ".omega", d.omega[i]);
      requireFinite(base + ".phase", d.phase[i]);
    }
    requireFinite(base + ".start", d.start);
    if (std::isnan(d.end) || d.end < d.start)
      throw rangeError(base + ".end", base + ".end must be >= start");
    if (d.kind == DisturbanceTerm::Kind::kGust)
      requirePositiveFinite(base + ".correlation_time", d.correlation_time);
  }

  if (s.integrator.type == IntegratorType::kDopri5) {
    requirePositiveFinite("integrator.rtol", s.integrator.rtol);
    requirePositiveFinite("integrator.atol", s.integrator.atol);
    if (s.integrator.max_substeps < 1)
      throw rangeError("integrator.max_substeps", "integrator.max_substeps must be >= 1");
  }

  // Gains: constructing the law validates them.
  try {
    control::Controller controller(s.controller.gains);
  } catch (const Error& e) {
    throw Error(e.kind(), e.code(), std::string("controller.") + e.what(), e.under("controller.gains").path());
  }
  const ObserverSettings& obs = s.controller.observer;
  if (obs.enabled) {
    requirePositiveFinite("controller.observer.bandwidth", obs.bandwidth);
    if (obs.Y)
      for (int i = 0; i < kDof; ++i) requirePositiveFinite("controller.observer.Y", (*obs.Y)[i]);
  }
  const double Ts = s.controller.sample_period;
  if (!std::isfinite(Ts) || Ts < 0.0)
    throw rangeError("controller.sample_period",
                      "controller.sample_period must be >= 0 (0: every step), got " + str(Ts));
  if (Ts > 0.0) {
    const double ratio = Ts / s.dt;
    if (!(ratio <= kMaxStepsPerControl))
      throw rangeError("controller.sample_period", "controller.sample_period (" + str(Ts) + " s) is more than " +
                                                      str(kMaxStepsPerControl) + " steps of dt (" + str(s.dt) + " s)");
    if (ratio < 1.0 - 1e-9 || std::abs(ratio - std::round(ratio)) > 1e-6 * ratio)
      throw rangeError("controller.sample_period",
                        "controller.sample_period (" + str(Ts) +
                            " s) must be a whole multiple of dt (" + str(s.dt) + " s)");
  }

  // Limits: > 0 or infinity (none); time constants: finite and >= 0 (0: no lag).
  for (int i = 0; i < kDof; ++i) {
    const std::string c = kCoordFieldSuffix(i);
    const ActuatorSettings& a = s.actuators;
    if (std::isnan(a.limits[i]) || !(a.limits[i] > 0.0))
      throw rangeError("actuators.limits." + c, "actuators.limits." + c + " must be > 0 (or null for none), got " + str(a.limits[i]));
    if (std::isnan(a.rate_limits[i]) || !(a.rate_limits[i] > 0.0))
      throw rangeError("actuators.rate_limits." + c,
                       "actuators.rate_limits." + c + " must be > 0 (or null for none), got " + str(a.rate_limits[i]));
    if (!std::isfinite(a.time_constants[i]) || a.time_constants[i] < 0.0)
      throw rangeError("actuators.time_constants." + c,
                       "actuators.time_constants." + c + " must be finite and >= 0 (0: no lag), got " + str(a.time_constants[i]));
  }
  if (s.controller.external) {
    const double timeout = s.controller.external->timeout;
    if (!isValidControlTimeout(timeout))
      throw rangeError("controller.external.timeout", "controller.external.timeout must be in (0, " +
                                                          str(kMaxControlTimeout) + "] s, got " + str(timeout));
  }

  if (!(s.divergence.max_abs_state > 0.0))
    throw rangeError("divergence.max_abs_state", "divergence.max_abs_state must be > 0");
  requireFinite("metrics.chattering_window_start", s.metrics.chattering_window_start);
}

}  // namespace amsim::sim
