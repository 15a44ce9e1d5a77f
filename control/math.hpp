// Element-wise nonlinearities used by the sliding-mode laws. All are defined at zero
// (sign(0) = 0, |0|^r = 0 for r > 0) so a state exactly on the surface stays finite.
#pragma once

#include "control/types.hpp"

#include <cmath>

namespace amsim::control {

inline double signum(double v) { return (v > 0.0) - (v < 0.0); }

// Boundary-layer saturation: v / l inside |v| <= l, sign(v) outside.
inline double sat(double v, double l) { return std::abs(v) <= l ? v / l : signum(v); }

// |v|^r sign(v), the odd power used by terminal attractors.
inline double signedPow(double v, double r) { return std::pow(std::abs(v), r) * signum(v); }

// sat with a boundary-layer width per coordinate.
template <int N>
Eigen::Matrix<double, N, 1> satVec(const Eigen::Matrix<double, N, 1>& v,
                                                const Eigen::Matrix<double, N, 1>& l) {
  Eigen::Matrix<double, N, 1> out;
  for (int i = 0; i < N; ++i) out[i] = sat(v[i], l[i]);
  return out;
}

template <int N>
Eigen::Matrix<double, N, 1> signVec(const Eigen::Matrix<double, N, 1>& v) {
  Eigen::Matrix<double, N, 1> out;
  for (int i = 0; i < N; ++i) out[i] = signum(v[i]);
  return out;
}

}  // namespace amsim::control
