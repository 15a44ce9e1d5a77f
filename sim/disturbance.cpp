#include "sim/disturbance.hpp"

#include <cmath>
#include <numbers>

namespace amsim::sim {

namespace {

// SplitMix64: a well-mixed 64-bit hash, so each (seed, slot, coordinate) draws an
// independent value without any generator state.
std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

double uniform01(std::uint64_t h) { return (static_cast<double>(h >> 11) + 0.5) * 0x1.0p-53; }

// A standard normal value for one gust slot (Box-Muller on two hashed uniforms).
// Coordinates 0..15 hash slot * 16 + coordinate (the 8-coordinate vehicle's values, kept as
// they were); 16 and beyond hash a separate, bit-inverted key so that no (slot, coordinate)
// pair shares another's.
double gustValue(std::uint64_t seed, std::int64_t slot, int coordinate) {
  const std::uint64_t key = coordinate < 16
                                ? static_cast<std::uint64_t>(slot) * 16 + static_cast<std::uint64_t>(coordinate)
                                : ~(static_cast<std::uint64_t>(slot) * 16 + static_cast<std::uint64_t>(coordinate - 16));
  const std::uint64_t base = mix(seed ^ mix(key));
  const double u1 = uniform01(mix(base));
  const double u2 = uniform01(mix(base + 1));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace

VecN DisturbanceTerm::at(double t) const {
  const int n = static_cast<int>(amplitude.size());
  switch (kind) {
    case Kind::kSinusoid: {
      if (!(t >= start && t < end)) return VecN::Zero(n);
      // The common case (the paper's) is one frequency and phase for every coordinate:
      // one sine instead of eight.
      bool uniform = true;
      for (int i = 1; i < n && uniform; ++i) uniform = omega[i] == omega[0] && phase[i] == phase[0];
      if (uniform) return amplitude * std::sin(omega[0] * t + phase[0]);
      VecN out(n);
      for (int i = 0; i < n; ++i) out[i] = amplitude[i] * std::sin(omega[i] * t + phase[i]);
      return out;
    }
    case Kind::kConstant:
      return (t >= start && t < end) ? amplitude : VecN::Zero(n);
    case Kind::kStep:
      return (t >= start && t < end) ? amplitude : VecN::Zero(n);
    case Kind::kGust: {
      if (t < start || t >= end) return VecN::Zero(n);
      // Cosine interpolation between independent normal values at slot boundaries:
      // continuous, smooth within a slot, correlated over about correlation_time.
      const double x = (t - start) / correlation_time;
      const double slot_d = std::floor(x);
      const auto slot = static_cast<std::int64_t>(slot_d);
      const double w = 0.5 - 0.5 * std::cos(std::numbers::pi * (x - slot_d));
      VecN out(n);
      for (int i = 0; i < n; ++i) {
        const double a = gustValue(seed, slot, i), b = gustValue(seed, slot + 1, i);
        out[i] = amplitude[i] * (a + (b - a) * w);
      }
      return out;
    }
  }
  return VecN::Zero(n);
}

VecN Disturbance::at(double t) const {
  VecN sum = VecN::Zero(coordinates);
  for (int k = 0; k < count; ++k) sum += terms[k].at(t);
  return sum;
}

Disturbance paperDisturbance(int coordinates) {
  Disturbance d;
  d.coordinates = coordinates;
  d.count = 1;
  d.terms[0].kind = DisturbanceTerm::Kind::kSinusoid;
  d.terms[0].amplitude = VecN::Ones(coordinates);
  d.terms[0].omega = VecN::Constant(coordinates, 0.5);
  d.terms[0].phase = VecN::Ones(coordinates);
  return d;
}

}  // namespace amsim::sim
