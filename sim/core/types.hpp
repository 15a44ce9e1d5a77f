// The fixed-size types every layer shares: the generalized coordinates, their names and
// the desired trajectory at one instant. Coordinates are always in the order
// xi = [x, y, z, phi, theta, psi, q1, q2].
#pragma once

#include <Eigen/Core>

#include <array>
#include <string_view>

namespace amsim {

inline constexpr int kDof = 8;

using Vec3 = Eigen::Matrix<double, 3, 1>;
using Vec8 = Eigen::Matrix<double, kDof, 1>;
using Mat3 = Eigen::Matrix<double, 3, 3>;
using Mat8 = Eigen::Matrix<double, kDof, kDof>;

// Names of the generalized coordinates, in the order used by every interface.
inline constexpr std::array<std::string_view, kDof> kCoordinateNames = {
    "x", "y", "z", "phi", "theta", "psi", "q1", "q2"};

// Desired trajectory at one instant: position, velocity and acceleration of xi_d.
struct ReferencePoint {
  Vec8 pos = Vec8::Zero();
  Vec8 vel = Vec8::Zero();
  Vec8 acc = Vec8::Zero();
};

}  // namespace amsim
