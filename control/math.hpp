// Element-wise nonlinearities used by the sliding-mode laws. All are defined at zero
// (sign(0) = 0, |0|^r = 0 for r > 0) so a state exactly on the surface stays finite.
#pragma once

#include "control/types.hpp"

#include <algorithm>
#include <cmath>

namespace amsim::control {

inline double signum(double v) { return (v > 0.0) - (v < 0.0); }

// Boundary-layer saturation: v / l inside |v| <= l, sign(v) outside.
inline double sat(double v, double l) { return std::abs(v) <= l ? v / l : signum(v); }

// |v|^r sign(v), the odd power used by terminal attractors.
inline double signedPow(double v, double r) { return std::pow(std::abs(v), r) * signum(v); }

// Backward-Euler (implicit) steps of the scalar reaching laws s_dot = -R(s): the x solving
// x + h R(x) = s for a step h >= 0. Each left side is strictly increasing in x (R is
// nondecreasing and odd), so the solution is unique, has the sign of s and |x| <= |s|; at
// h = 0 it is s itself.

// R(x) = k x + K sat_l(x) (k, K >= 0, l > 0): piecewise linear, in closed form.
inline double implicitSatReach(double s, double h, double k, double K, double l) {
  const double inside = s / (1.0 + h * (k + K / l));
  if (std::abs(inside) <= l) return inside;
  return (s - h * K * signum(s)) / (1.0 + h * k);
}

// R(x) = kappa x + eps Sign(x), Sign set-valued at 0 ([-1, 1]): x = 0 when |s| <= h eps
// (the discontinuous term then takes the value s / (h eps) in [-1, 1]).
inline double implicitSignReach(double s, double h, double kappa, double eps) {
  if (std::abs(s) <= h * eps) return 0.0;
  return (s - h * eps * signum(s)) / (1.0 + h * kappa);
}

// R(x) = mu1 x + mu2 |x|^kappa sign(x) (0 < kappa < 1): no closed form. Solved for the
// power term's value w = |x|^kappa, where g(w) = a w^(1/kappa) + b w - |s| (a = 1 + h mu1,
// b = h mu2) is increasing and convex: Newton's method from an upper bound then decreases
// monotonically to the root, without overshoot, and stops when it no longer decreases (at
// most a few dozen iterations; a fixed cap keeps the cost bounded and the result
// deterministic).
inline double implicitPowerReach(double s, double h, double mu1, double mu2, double kappa) {
  const double target = std::abs(s);
  const double a = 1.0 + h * mu1;
  const double b = h * mu2;
  if (target == 0.0 || b == 0.0) return s / a;
  const double inv_kappa = 1.0 / kappa;
  double w = std::min(target / b, std::pow(target / a, kappa));  // both bound the root above
  for (int it = 0; it < 200; ++it) {
    const double y = std::pow(w, inv_kappa);
    const double g = a * y + b * w - target;
    if (!(g > 0.0)) break;
    const double next = w - g / (a * inv_kappa * y / w + b);
    if (!(next < w)) break;
    w = next > 0.0 ? next : 0.5 * w;
  }
  return std::copysign(std::pow(w, inv_kappa), s);
}

// |v| and |v|^2. For the paper vehicle's 8 coordinates by the fixed-size reduction, whose
// summation order differs from the run-time-sized one: the 8-coordinate laws' results
// stay bit-identical to the fixed-size code they were written as.
inline double squaredNormOf(const VecN& v) {
  return v.size() == kDof ? Eigen::Map<const Vec8>(v.data()).squaredNorm() : v.squaredNorm();
}
inline double normOf(const VecN& v) { return v.size() == kDof ? Eigen::Map<const Vec8>(v.data()).norm() : v.norm(); }

// M v, for the paper vehicle's 8 coordinates by the fixed-size product (unrolled; the
// run-time-sized one goes through Eigen's general kernel, a tenth of the paper's step).
inline VecN timesMatrix(const MatN& M, const VecN& v) {
  if (v.size() == kDof) return VecN(Eigen::Map<const Mat8>(M.data()) * Eigen::Map<const Vec8>(v.data()));
  return M * v;
}

// A per-coordinate vector of compile-time size N: kDof for the paper vehicle (fixed-size
// code, as the 8-coordinate laws were written: unrolled, and bit-identical to them), or
// Eigen::Dynamic for any other vehicle. A law's evaluation is written once for N and run
// at the size of its input.
template <int N>
using CoordVector = Eigen::Matrix<double, N, 1, 0, (N == Eigen::Dynamic ? kMaxCoordinates : N), 1>;

template <int N>
Eigen::Map<const CoordVector<N>> viewAs(const VecN& v) {
  return Eigen::Map<const CoordVector<N>>(v.data(), v.size());
}

// sat with a boundary-layer width per coordinate.
template <int N>
CoordVector<N> satVec(const CoordVector<N>& v, const CoordVector<N>& l) {
  CoordVector<N> out;
  out.resize(v.size());
  for (int i = 0; i < v.size(); ++i) out[i] = sat(v[i], l[i]);
  return out;
}
inline VecN satVec(const VecN& v, const VecN& l) {
  VecN out(v.size());
  for (int i = 0; i < v.size(); ++i) out[i] = sat(v[i], l[i]);
  return out;
}

inline VecN signVec(const VecN& v) {
  VecN out(v.size());
  for (int i = 0; i < v.size(); ++i) out[i] = signum(v[i]);
  return out;
}

}  // namespace amsim::control
