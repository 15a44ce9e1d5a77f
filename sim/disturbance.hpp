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
  Vec8 amplitude = Vec8::Zero();
  Vec8 omega = Vec8::Zero();  // rad/s
  Vec8 phase = Vec8::Zero();  // rad
  double start = 0.0;
  double end = std::numeric_limits<double>::infinity();
  double correlation_time = 0.5;  // s
  std::uint64_t seed = 1;

  Vec8 at(double t) const;
};

struct Disturbance {
  static constexpr int kMaxTerms = 8;
  std::array<DisturbanceTerm, kMaxTerms> terms{};
  int count = 0;

  Vec8 at(double t) const;
};

// The paper's f_i(t) = sin(1 + 0.5 t) on every coordinate.
Disturbance paperDisturbance();

}  // namespace amsim::sim
