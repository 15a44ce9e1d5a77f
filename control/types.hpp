// Plain fixed-size types shared by the controllers, the observer and the simulation.
// Coordinates are always in the order xi = [x, y, z, phi, theta, psi, q1, q2].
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

// The nominal model's terms at the current state, as the controller believes them:
// M0(xi), C0(xi, xi_dot) xi_dot and G0(xi). The caller evaluates them; controllers never
// see the true plant.
struct NominalDynamics {
  Mat8 M = Mat8::Identity();
  Vec8 C_xidot = Vec8::Zero();
  Vec8 G = Vec8::Zero();
};

// Everything a controller reads at one sample instant.
struct ControlInput {
  Vec8 xi = Vec8::Zero();
  Vec8 xi_dot = Vec8::Zero();
  ReferencePoint ref;
  NominalDynamics nominal;
};

// What a controller returns: the generalized force before disturbance compensation
// (tau), its sliding variables and its adaptive gains (zeros for fixed-gain laws).
struct ControlOutput {
  Vec8 tau = Vec8::Zero();
  Vec8 s = Vec8::Zero();
  Vec3 c_hat = Vec3::Zero();
};

}  // namespace amsim
