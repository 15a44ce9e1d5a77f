#include "sim/scenario.hpp"

#include "sim/core/error.hpp"
#include "sim/model.hpp"
#include "sim/tree_model.hpp"

#include <cmath>
#include <limits>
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

// A per-coordinate vector must have one value per coordinate.
void requireCoordinates(const std::string& field, Eigen::Index size, int coordinates) {
  if (size != coordinates)
    throw rangeError(field, field + " has " + std::to_string(size) + " values; the vehicle has " +
                                std::to_string(coordinates) + " coordinates");
}

// `v` resized to n entries, the entries beyond its last taking `fill` (or, with fill NaN,
// the last entry's value).
VecN resized(const VecN& v, int n, double fill) {
  if (v.size() == n) return v;
  VecN out(n);
  for (int i = 0; i < n; ++i)
    out[i] = i < v.size() ? v[i] : (std::isnan(fill) && v.size() > 0 ? v[v.size() - 1] : fill);
  return out;
}

}  // namespace

int UrdfVehicle::armCoordinates() const { return tree ? movingJointCount(*tree) : 0; }

int Scenario::coordinates() const { return closedForm() ? kDof : kBaseCoordinates + urdf->armCoordinates(); }

std::vector<std::string> coordinateNames(const Scenario& s) {
  std::vector<std::string> names;
  for (int i = 0; i < kBaseCoordinates; ++i) names.emplace_back(kCoordinateNames[i]);
  if (s.closedForm()) {
    names.emplace_back(kCoordinateNames[6]);
    names.emplace_back(kCoordinateNames[7]);
    return names;
  }
  // mergeFixedJoints keeps body order, so the moving joints in body order are the arm
  // coordinates in order.
  for (const TreeBody& body : s.urdf->tree->bodies)
    if (body.parent >= 0 && body.joint != JointType::kFixed) names.push_back(body.joint_name);
  return names;
}

std::vector<bool> linearCoordinates(const Scenario& s) {
  std::vector<bool> linear = {true, true, true, false, false, false};
  if (s.closedForm()) {
    linear.resize(kDof, false);
    return linear;
  }
  for (const TreeBody& body : s.urdf->tree->bodies)
    if (body.parent >= 0 && body.joint != JointType::kFixed) linear.push_back(body.joint == JointType::kPrismatic);
  return linear;
}

void resizeDefaultsToVehicle(Scenario& s) {
  const int n = s.coordinates();
  constexpr double kLast = std::numeric_limits<double>::quiet_NaN();
  if (s.reference.count != n) {
    const Reference paper = paperReference(n);
    for (int i = s.reference.count; i < n; ++i) s.reference.terms[i] = paper.terms[i];
    s.reference.count = n;
  }
  if (s.disturbance.coordinates != n) {
    for (int k = 0; k < Disturbance::kMaxTerms; ++k) {
      DisturbanceTerm& d = s.disturbance.terms[k];
      d.amplitude = resized(d.amplitude, n, kLast);
      d.omega = resized(d.omega, n, kLast);
      d.phase = resized(d.phase, n, kLast);
    }
    s.disturbance.coordinates = n;
  }
  s.controller.gains = control::gainsForCoordinates(s.controller.gains, n);
  if (s.controller.observer.Y) s.controller.observer.Y = resized(*s.controller.observer.Y, n, kLast);
  s.xi0 = resized(s.xi0, n, 0.0);
  s.xi_dot0 = resized(s.xi_dot0, n, 0.0);
  s.actuators.limits = resized(s.actuators.limits, n, std::numeric_limits<double>::infinity());
  s.actuators.rate_limits = resized(s.actuators.rate_limits, n, std::numeric_limits<double>::infinity());
  s.actuators.time_constants = resized(s.actuators.time_constants, n, 0.0);
  s.metrics.settling_tolerance = resized(s.metrics.settling_tolerance, n, kLast);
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

  const int n = s.coordinates();
  const std::vector<std::string> names = coordinateNames(s);
  requireCoordinates("initial.xi", s.xi0.size(), n);
  requireCoordinates("initial.xi_dot", s.xi_dot0.size(), n);
  requireCoordinates("reference", s.reference.count, n);
  requireCoordinates("metrics.settling_tolerance", s.metrics.settling_tolerance.size(), n);
  requireCoordinates("disturbance", s.disturbance.coordinates, n);
  requireCoordinates("actuators.limits", s.actuators.limits.size(), n);
  requireCoordinates("actuators.rate_limits", s.actuators.rate_limits.size(), n);
  requireCoordinates("actuators.time_constants", s.actuators.time_constants.size(), n);
  if (!s.externalControl()) requireCoordinates("controller.gains", control::gainCoordinates(s.controller.gains), n);
  if (s.controller.observer.Y) requireCoordinates("controller.observer.Y", s.controller.observer.Y->size(), n);
  for (int i = 0; i < n; ++i) {
    requireFinite("initial.xi." + names[i], s.xi0[i]);
    requireFinite("initial.xi_dot." + names[i], s.xi_dot0[i]);
    const ReferenceTerm& r = s.reference.terms[i];
    const std::string ref = "reference." + names[i];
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
    requireCoordinates(base + ".amplitude", d.amplitude.size(), n);
    requireCoordinates(base + ".omega", d.omega.size(), n);
    requireCoordinates(base + ".phase", d.phase.size(), n);
    for (int i = 0; i < n; ++i) {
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
      for (int i = 0; i < n; ++i) requirePositiveFinite("controller.observer.Y", (*obs.Y)[i]);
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
  for (int i = 0; i < n; ++i) {
    const std::string& c = names[i];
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
