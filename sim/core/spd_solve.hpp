// Solves A x = b for a small fixed-size symmetric positive definite A by Cholesky.
// Eigen's LLT runs an 8x8 matrix through its blocked, dynamic-size kernels (about 1,700
// instructions per factorization on this model); with the size known at compile time
// the loops unroll to a fraction of that, and the plant solves this five times a step.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <limits>

namespace amsim {

// Returns false (and fills x with NaN) when A is not positive definite, so a diverging
// state shows up as a non-finite result instead of garbage. Reads only A's lower triangle
// (the diagonal included), so a caller may leave the upper one unset.
template <int N>
bool solveSpd(const Eigen::Matrix<double, N, N>& A, const Eigen::Matrix<double, N, 1>& b,
              Eigen::Matrix<double, N, 1>& x) {
  double L[N][N];
  double inv_diag[N];
  for (int j = 0; j < N; ++j) {
    double d = A(j, j);
    for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
    if (!(d > 0.0)) {
      x.setConstant(std::numeric_limits<double>::quiet_NaN());
      return false;
    }
    const double l = std::sqrt(d);
    inv_diag[j] = 1.0 / l;
    for (int i = j + 1; i < N; ++i) {
      double v = A(i, j);
      for (int k = 0; k < j; ++k) v -= L[i][k] * L[j][k];
      L[i][j] = v * inv_diag[j];
    }
  }
  double y[N];
  for (int i = 0; i < N; ++i) {
    double v = b[i];
    for (int k = 0; k < i; ++k) v -= L[i][k] * y[k];
    y[i] = v * inv_diag[i];
  }
  for (int i = N - 1; i >= 0; --i) {
    double v = y[i];
    for (int k = i + 1; k < N; ++k) v -= L[k][i] * x[k];
    x[i] = v * inv_diag[i];
  }
  return true;
}

}  // namespace amsim
