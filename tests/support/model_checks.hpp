// Checks the model tests share: a relative error, and C(xi, xi_dot) xi_dot from the
// Christoffel symbols of central differences of M,
//   C_ij = sum_k 1/2 (dM_ij/dxi_k + dM_ik/dxi_j - dM_jk/dxi_i) xi_dot_k,
// with the skew symmetry of M_dot - 2C, for any model of any size.
#pragma once

#include <Eigen/Core>
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

namespace amsim::test {

inline double relativeError(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-300);
}

struct ChristoffelCheck {
  Eigen::VectorXd C_xidot;  // C xi_dot from the Christoffel symbols
  double skew_residual;     // |N + N'| with N = M_dot - 2C (zero when N is skew)
  double mdot_norm;         // |M_dot|
};

// `mass_matrix(xi)` returns M(xi) (any Eigen matrix).
template <class MassMatrix>
ChristoffelCheck christoffelCheck(MassMatrix mass_matrix, const Eigen::VectorXd& xi, const Eigen::VectorXd& xi_dot,
                                  double h = 1e-6) {
  const int n = static_cast<int>(xi.size());
  std::vector<Eigen::MatrixXd> dM(n);
  for (int k = 0; k < n; ++k) {
    Eigen::VectorXd xp = xi, xm = xi;
    xp[k] += h;
    xm[k] -= h;
    dM[k] = (Eigen::MatrixXd(mass_matrix(xp)) - Eigen::MatrixXd(mass_matrix(xm))) / (2 * h);
  }
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(n, n), Mdot = Eigen::MatrixXd::Zero(n, n);
  for (int k = 0; k < n; ++k) Mdot += dM[k] * xi_dot[k];
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) C(i, j) += 0.5 * (dM[k](i, j) + dM[j](i, k) - dM[i](j, k)) * xi_dot[k];
  const Eigen::MatrixXd N = Mdot - 2 * C;
  return {C * xi_dot, (N + N.transpose()).norm(), Mdot.norm()};
}

// Expects `model`'s C xi_dot at (xi, xi_dot) to equal the Christoffel symbols' to 1e-6 and
// M_dot - 2C to be skew. `Dynamics` is the model's result type (M, C_xidot).
template <class Dynamics, class Model, class Vec>
void expectCoriolisMatchesChristoffel(const Model& model, const Vec& xi, const Vec& xi_dot, int trial) {
  const ChristoffelCheck check = christoffelCheck(
      [&](const Eigen::VectorXd& x) {
        Dynamics d;
        model.evaluate(Vec(x), xi_dot, d);
        return d.M;
      },
      xi, xi_dot);
  Dynamics d;
  model.evaluate(xi, xi_dot, d);
  EXPECT_LT(relativeError(check.C_xidot, d.C_xidot), 1e-6) << "trial " << trial;
  EXPECT_LT(check.skew_residual, 1e-6 * std::max(check.mdot_norm, 1.0)) << "trial " << trial;
}

}  // namespace amsim::test
