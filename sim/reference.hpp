// Desired trajectories xi_d(t), one analytic term per coordinate, with exact first and
// second derivatives (the controllers feed forward xi_ddot_d).
#pragma once

#include "sim/core/types.hpp"

#include <array>

namespace amsim::sim {

struct ReferenceTerm {
  enum class Kind {
    kConstant,    // value
    kStep,        // initial before `time`, final from `time` on
    kSmoothStep,  // quintic (minimum-jerk) from initial to final over [time, time + duration]
    kSinusoid,    // offset + amplitude sin(omega t + phase)
  };
  Kind kind = Kind::kConstant;
  double value = 0.0;
  double initial = 0.0;
  double final_value = 0.0;
  double time = 0.0;
  double duration = 1.0;
  double offset = 0.0;
  double amplitude = 0.0;
  double omega = 0.0;  // rad/s
  double phase = 0.0;  // rad

  static ReferenceTerm constant(double value);
  static ReferenceTerm sinusoid(double offset, double amplitude, double omega, double phase);

  // Position, velocity and acceleration at time t.
  void evaluate(double t, double& pos, double& vel, double& acc) const;
};

struct Reference {
  // One term per coordinate: terms[0 .. count).
  std::array<ReferenceTerm, kMaxCoordinates> terms;
  int count = kDof;

  ReferencePoint at(double t) const;
  // The same into `out`, whose vectors are resized only when their size differs.
  void at(double t, ReferencePoint& out) const;
};

// The paper's trajectory: x = sin(pi t/2), y = cos(pi t/2), z = 6, phi = 0.1 sin(0.5 t),
// theta = 0.1 cos(0.5 t), psi = 1, q1 = q2 = 0.5; for a vehicle of `coordinates`
// coordinates, every arm coordinate holds 0.5 as q1 and q2 do.
Reference paperReference(int coordinates = kDof);

}  // namespace amsim::sim
