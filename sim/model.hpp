// The 8-DOF Euler-Lagrange model of the quadrotor with its two-link arm:
//   M(xi) xi_ddot + C(xi, xi_dot) xi_dot + G(xi) = u + f.
// Immutable once built; share it by const reference between any number of sessions.
#pragma once

#include "control/types.hpp"
#include "sim/model_params.hpp"

#include <stdexcept>
#include <string>

namespace amsim::sim {

// A parameter failed validation; `field` names it (e.g. "links.1.length").
class ModelError : public std::invalid_argument {
 public:
  ModelError(std::string field, const std::string& message)
      : std::invalid_argument(message), field_(std::move(field)) {}
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

// The model's terms at one state: inertia matrix, Coriolis/centrifugal vector, gravity.
struct Dynamics {
  Mat8 M;
  Vec8 C_xidot;
  Vec8 G;
};

// Points of the vehicle in the inertial frame, for drawing and for checks.
struct VehiclePose {
  Vec3 base;       // base centre of mass
  Mat3 R_IB;       // body orientation
  Vec3 joint1;     // joint 1 axis point
  Vec3 joint2;     // joint 2 axis point
  Vec3 tip;        // end of link 2
  Vec3 link1_com;
  Vec3 link2_com;
};

class Model {
 public:
  // Throws ModelError naming the field when a parameter is non-finite or out of range.
  explicit Model(const ModelParams& params = ModelParams{});

  const ModelParams& params() const { return params_; }
  double totalMass() const { return total_mass_; }

  // Fills M(xi), C(xi, xi_dot) xi_dot and G(xi). Exact (closed form in body-frame
  // quasi-velocities, see docs/model.md); no allocation.
  void evaluate(const Vec8& xi, const Vec8& xi_dot, Dynamics& out) const;

  // xi_ddot = M^-1 (force - C xi_dot - G): the plant's acceleration under a generalized
  // force, solved in the quasi-velocities without forming M (cheaper than evaluate() plus
  // an 8x8 solve). NaN when M is singular (theta = +-pi/2).
  void forwardDynamics(const Vec8& xi, const Vec8& xi_dot, const Vec8& force, Vec8& xi_ddot) const;

  double kineticEnergy(const Vec8& xi, const Vec8& xi_dot) const;
  double potentialEnergy(const Vec8& xi) const;
  VehiclePose pose(const Vec8& xi) const;

 private:
  ModelParams params_;
  double total_mass_;
};

// R_IB = Rz(psi) Ry(theta) Rx(phi).
Mat3 rotationZYX(double phi, double theta, double psi);
// w_B = Q(phi, theta) [phi_dot, theta_dot, psi_dot].
Mat3 eulerRateToBodyRate(double phi, double theta);

}  // namespace amsim::sim
