// The types every layer shares: the generalized coordinates, their names and the desired
// trajectory at one instant. Coordinates are always in the order
// xi = [x, y, z, phi, theta, psi, q_1 .. q_n]: the six base coordinates, then the arm's
// joints. The paper's vehicle has n = 2 (8 coordinates); a URDF vehicle has up to
// kMaxArmJoints.
#pragma once

#include <Eigen/Core>

#include <array>
#include <string>
#include <string_view>

namespace amsim {

// The paper's vehicle: the closed-form model's coordinate count (sim::Model).
inline constexpr int kDof = 8;
inline constexpr int kBaseCoordinates = 6;
// Arm coordinates one vehicle may have (two 7-joint arms), and with the base's the size
// every per-coordinate vector is built for: stored inline, never on the heap.
inline constexpr int kMaxArmJoints = 14;
inline constexpr int kMaxCoordinates = kBaseCoordinates + kMaxArmJoints;

using Vec3 = Eigen::Matrix<double, 3, 1>;
using Mat3 = Eigen::Matrix<double, 3, 3>;
// The closed-form model's fixed-size vectors and matrices.
using Vec8 = Eigen::Matrix<double, kDof, 1>;
using Mat8 = Eigen::Matrix<double, kDof, kDof>;
// Per-coordinate vectors and matrices of any vehicle: sized 6 + n once, at construction.
using VecN = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxCoordinates, 1>;
using MatN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxCoordinates, kMaxCoordinates>;

// Names of the paper vehicle's coordinates, in the order used by every interface.
inline constexpr std::array<std::string_view, kDof> kCoordinateNames = {
    "x", "y", "z", "phi", "theta", "psi", "q1", "q2"};

// A coordinate's positional name where the vehicle's own names are not at hand (control/
// validates gains without knowing the vehicle): the base's names, then q1, q2, ...
inline std::string coordinateLabel(int i) {
  if (i >= 0 && i < kBaseCoordinates) return std::string(kCoordinateNames[i]);
  return "q" + std::to_string(i - kBaseCoordinates + 1);
}

// Desired trajectory at one instant: position, velocity and acceleration of xi_d.
struct ReferencePoint {
  VecN pos = VecN::Zero(kDof);
  VecN vel = VecN::Zero(kDof);
  VecN acc = VecN::Zero(kDof);
};

}  // namespace amsim
