// External disturbance f(t) on the generalized coordinates: a sum of up to kMaxTerms
// terms, each a function of time only, so it can be evaluated at any integrator stage
// without state and replays exactly.
#pragma once

#include "sim/core/types.hpp"

#include <array>
#include <cstdint>
#include <limits>

namespace amsim::sim {

struct DisturbanceTerm {
  // Every kind is active only while start <= t < end (default: always).
  enum class Kind {
    kSinusoid,  // amplitude sin(omega t + phase)
    kConstant,  // amplitude
    kStep,      // amplitude (a constant that switches on at start)
    kGust,      // smooth seeded random: std-dev amplitude, new value every correlation_time
  };
  Kind kind = Kind::kSinusoid;
  // One entry per coordinate (6 + n; the defaults are the paper's 8).
  VecN amplitude = VecN::Zero(kDof);
  VecN omega = VecN::Zero(kDof);  // rad/s
  VecN phase = VecN::Zero(kDof);  // rad
  double start = 0.0;
  double end = std::numeric_limits<double>::infinity();
  double correlation_time = 0.5;  // s
  std::uint64_t seed = 1;

  VecN at(double t) const;
};

struct Disturbance {
  static constexpr int kMaxTerms = 8;
  std::array<DisturbanceTerm, kMaxTerms> terms{};
  int count = 0;

  // Sized like the terms (zeros of size `coordinates` without any).
  int coordinates = kDof;
  VecN at(double t) const;
};

// The paper's f_i(t) = sin(1 + 0.5 t) on every coordinate (of `coordinates`).
Disturbance paperDisturbance(int coordinates = kDof);

}  // namespace amsim::sim
