// Solves A x = b for a small fixed-size symmetric positive definite A by Cholesky.
// Eigen's LLT runs an 8x8 matrix through its blocked, dynamic-size kernels (about 1,700
// instructions per factorization on this model); with the size known at compile time
// the loops unroll to a fraction of that, and the plant solves this five times a step.
#pragma once

#include "sim/core/types.hpp"

#include <Eigen/Core>

#include <cmath>
#include <limits>

namespace amsim {

// The Cholesky factor A = L L' of a small SPD matrix, for solving with A more than once.
template <int N>
struct SpdFactor {
  double L[N][N];
  double inv_diag[N];  // 1 / L(i, i)
  bool ok = false;     // false when A is not positive definite
};

// Reads only A's lower triangle (the diagonal included), so a caller may leave the upper
// one unset. Returns f.ok.
template <int N>
bool factorSpd(const Eigen::Matrix<double, N, N>& A, SpdFactor<N>& f) {
  f.ok = false;
  for (int j = 0; j < N; ++j) {
    double d = A(j, j);
    for (int k = 0; k < j; ++k) d -= f.L[j][k] * f.L[j][k];
    if (!(d > 0.0)) return false;
    const double l = std::sqrt(d);
    f.inv_diag[j] = 1.0 / l;
    for (int i = j + 1; i < N; ++i) {
      double v = A(i, j);
      for (int k = 0; k < j; ++k) v -= f.L[i][k] * f.L[j][k];
      f.L[i][j] = v * f.inv_diag[j];
    }
  }
  f.ok = true;
  return true;
}

// x = A^-1 b from A's factor; x is NaN when A was not positive definite, so a diverging
// state shows up as a non-finite result instead of garbage.
template <int N>
bool solveFactored(const SpdFactor<N>& f, const Eigen::Matrix<double, N, 1>& b, Eigen::Matrix<double, N, 1>& x) {
  if (!f.ok) {
    x.setConstant(std::numeric_limits<double>::quiet_NaN());
    return false;
  }
  double y[N];
  for (int i = 0; i < N; ++i) {
    double v = b[i];
    for (int k = 0; k < i; ++k) v -= f.L[i][k] * y[k];
    y[i] = v * f.inv_diag[i];
  }
  for (int i = N - 1; i >= 0; --i) {
    double v = y[i];
    for (int k = i + 1; k < N; ++k) v -= f.L[k][i] * x[k];
    x[i] = v * f.inv_diag[i];
  }
  return true;
}

// Returns false (and fills x with NaN) when A is not positive definite. Reads only A's
// lower triangle.
template <int N>
bool solveSpd(const Eigen::Matrix<double, N, N>& A, const Eigen::Matrix<double, N, 1>& b,
              Eigen::Matrix<double, N, 1>& x) {
  SpdFactor<N> f;
  factorSpd(A, f);
  return solveFactored(f, b, x);
}

// The same for a matrix whose size is known only at run time (up to kMaxCoordinates):
// the observer's dense solve with a URDF vehicle's nominal inertia. Same algorithm, same
// NaN on failure, no allocation.
inline bool solveSpd(const MatN& A, const VecN& b, VecN& x) {
  const int n = static_cast<int>(A.rows());
  x.resize(n);
  double L[kMaxCoordinates][kMaxCoordinates];
  double inv_diag[kMaxCoordinates];
  for (int j = 0; j < n; ++j) {
    double d = A(j, j);
    for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
    if (!(d > 0.0)) {
      x.setConstant(std::numeric_limits<double>::quiet_NaN());
      return false;
    }
    const double l = std::sqrt(d);
    inv_diag[j] = 1.0 / l;
    for (int i = j + 1; i < n; ++i) {
      double v = A(i, j);
      for (int k = 0; k < j; ++k) v -= L[i][k] * L[j][k];
      L[i][j] = v * inv_diag[j];
    }
  }
  double y[kMaxCoordinates];
  for (int i = 0; i < n; ++i) {
    double v = b[i];
    for (int k = 0; k < i; ++k) v -= L[i][k] * y[k];
    y[i] = v * inv_diag[i];
  }
  for (int i = n - 1; i >= 0; --i) {
    double v = y[i];
    for (int k = i + 1; k < n; ++k) v -= L[k][i] * x[k];
    x[i] = v * inv_diag[i];
  }
  return true;
}

}  // namespace amsim
