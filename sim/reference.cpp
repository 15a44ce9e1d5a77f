#include "sim/reference.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace amsim::sim {

ReferenceTerm ReferenceTerm::constant(double value) {
  ReferenceTerm term;
  term.kind = Kind::kConstant;
  term.value = value;
  return term;
}

ReferenceTerm ReferenceTerm::sinusoid(double offset, double amplitude, double omega,
                                      double phase) {
  ReferenceTerm term;
  term.kind = Kind::kSinusoid;
  term.offset = offset;
  term.amplitude = amplitude;
  term.omega = omega;
  term.phase = phase;
  return term;
}

void ReferenceTerm::evaluate(double t, double& pos, double& vel, double& acc) const {
  switch (kind) {
    case Kind::kConstant:
      pos = value, vel = 0.0, acc = 0.0;
      return;
    case Kind::kStep:
      pos = t < time ? initial : final_value, vel = 0.0, acc = 0.0;
      return;
    case Kind::kSmoothStep: {
      const double u = std::clamp((t - time) / duration, 0.0, 1.0);
      const double span = final_value - initial;
      // 10u^3 - 15u^4 + 6u^5: zero velocity and acceleration at both ends.
      pos = initial + span * u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
      const bool moving = t > time && t < time + duration;
      vel = moving ? span / duration * 30.0 * u * u * (1.0 - u) * (1.0 - u) : 0.0;
      acc = moving ? span / (duration * duration) * 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) : 0.0;
      return;
    }
    case Kind::kSinusoid: {
      const double arg = omega * t + phase;
      const double s = std::sin(arg), c = std::cos(arg);
      pos = offset + amplitude * s;
      vel = amplitude * omega * c;
      acc = -amplitude * omega * omega * s;
      return;
    }
  }
}

ReferencePoint Reference::at(double t) const {
  ReferencePoint out;
  at(t, out);
  return out;
}

void Reference::at(double t, ReferencePoint& out) const {
  out.pos.resize(count);
  out.vel.resize(count);
  out.acc.resize(count);
  for (int i = 0; i < count; ++i) terms[i].evaluate(t, out.pos[i], out.vel[i], out.acc[i]);
}

Reference paperReference(int coordinates) {
  using std::numbers::pi;
  Reference r;
  r.count = coordinates;
  r.terms[0] = ReferenceTerm::sinusoid(0.0, 1.0, pi / 2.0, 0.0);       // x = sin(pi t / 2)
  r.terms[1] = ReferenceTerm::sinusoid(0.0, 1.0, pi / 2.0, pi / 2.0);  // y = cos(pi t / 2)
  r.terms[2] = ReferenceTerm::constant(6.0);
  r.terms[3] = ReferenceTerm::sinusoid(0.0, 0.1, 0.5, 0.0);       // phi = 0.1 sin(0.5 t)
  r.terms[4] = ReferenceTerm::sinusoid(0.0, 0.1, 0.5, pi / 2.0);  // theta = 0.1 cos(0.5 t)
  r.terms[5] = ReferenceTerm::constant(1.0);
  for (int i = kBaseCoordinates; i < coordinates; ++i) r.terms[i] = ReferenceTerm::constant(0.5);
  return r;
}

}  // namespace amsim::sim
