// The 8-DOF Euler-Lagrange model of the quadrotor with its two-link arm:
//   M(xi) xi_ddot + C(xi, xi_dot) xi_dot + G(xi) = u + f.
// Immutable once built; share it by const reference between any number of sessions.
#pragma once

#include "sim/core/types.hpp"
#include "sim/core/error.hpp"
#include "sim/core/spd_solve.hpp"
#include "sim/model_params.hpp"
#include "sim/planar_arm.hpp"

#include <optional>


namespace amsim::sim {

// The model's terms at one state: inertia matrix, Coriolis/centrifugal vector, gravity.
struct Dynamics {
  Mat8 M;
  Vec8 C_xidot;
  Vec8 G;
};

// The model at one state in the body-frame quasi-velocities nu = (v_B, w_B, q_dot) =
// J(xi) xi_dot, J = blkdiag(R_IB', Q, I2): kinetic energy K = 1/2 nu' Mt(q) nu, so
// M = J' Mt J; Kane's equations in nu give C xi_dot = J' b, with b the velocity-product
// inertia forces of the three bodies (including the part from J_dot xi_dot), and
// G = -J' g_nu with g_nu the generalized gravity force. Computing these once serves both
// M, C xi_dot, G and the forward dynamics at that state. See docs/model.md.
struct ModelTerms {
  Mat3 R, Q;
  double sf, cf, st, ct;  // sin/cos of phi and theta
  // Mt by blocks; Mt_vv = total mass * I, Mt_vw = -skew(first_moment).
  Vec3 first_moment;  // sum of the links' m_i c_i in the base frame
  Mat3 Mt_vw, Mt_ww;
  Eigen::Matrix<double, 3, 2> Mt_vq, Mt_wq;
  Eigen::Matrix2d Mt_qq;
  Vec3 b_v, b_w;
  Eigen::Vector2d b_q;
  Vec3 g_v, g_w;
  Eigen::Vector2d g_q;
};

// M's factorization at one state (the 5x5 Schur complement's Cholesky factor and Q^-1),
// for more than one solve there: the simulation solves at a sample for the observer and
// for the next step's first integrator stage.
struct InertiaFactor {
  Mat3 Q_inv;
  SpdFactor<5> schur;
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
  Mat3 R_link1;    // link 1's orientation in the inertial frame (R_IB R_B,link1)
  Mat3 R_link2;    // link 2's orientation in the inertial frame
};

// Which formulas computeTerms() uses. kAuto takes the planar arm's closed forms when both
// joint axes are along +-y_B (the default geometry), decided once from the parameters;
// kGeneral always takes the general formulas (any axes), for comparing the two.
enum class ArmPath { kAuto, kGeneral };

class Model {
 public:
  // Throws an Error (kInvalidInput) naming the field (relative to the model: "links.1.length") when a
  // parameter is non-finite or out of range.
  explicit Model(const ModelParams& params = ModelParams{}, ArmPath path = ArmPath::kAuto);

  const ModelParams& params() const { return params_; }
  double totalMass() const { return total_mass_; }
  // True when computeTerms() takes the planar arm's closed forms.
  bool usesPlanarArm() const { return planar_.has_value(); }

  // Fills M(xi), C(xi, xi_dot) xi_dot and G(xi). Exact (closed form in body-frame
  // quasi-velocities, see docs/model.md); no allocation.
  void evaluate(const Vec8& xi, const Vec8& xi_dot, Dynamics& out) const;

  // xi_ddot = M^-1 (force - C xi_dot - G): the plant's acceleration under a generalized
  // force, solved in the quasi-velocities without forming M (cheaper than evaluate() plus
  // an 8x8 solve). NaN when M is singular (theta = +-pi/2).
  void forwardDynamics(const Vec8& xi, const Vec8& xi_dot, const Vec8& force, Vec8& xi_ddot) const;

  // The same two results in two stages, for a caller that needs both at one state (the
  // simulation: the controller's model and the integrator's first stage).
  void computeTerms(const Vec8& xi, const Vec8& xi_dot, ModelTerms& terms) const;
  void dynamics(const ModelTerms& terms, Dynamics& out) const;
  void forwardDynamics(const ModelTerms& terms, const Vec8& force, Vec8& xi_ddot) const;
  // x = M^-1 rhs at the state of `terms`, by the same structured solve (NaN when M is
  // singular).
  void solveInertia(const ModelTerms& terms, const Vec8& rhs, Vec8& x) const;
  // The same two with M factored once (factorInertia) for several solves at one state;
  // the results are bit-identical to the calls above.
  void factorInertia(const ModelTerms& terms, InertiaFactor& factor) const;
  void forwardDynamics(const ModelTerms& terms, const InertiaFactor& factor, const Vec8& force,
                       Vec8& xi_ddot) const;
  void solveInertia(const ModelTerms& terms, const InertiaFactor& factor, const Vec8& rhs, Vec8& x) const;

  double kineticEnergy(const Vec8& xi, const Vec8& xi_dot) const;
  double potentialEnergy(const Vec8& xi) const;
  VehiclePose pose(const Vec8& xi) const;

 private:
  ModelParams params_;
  double total_mass_;
  std::optional<detail::PlanarArm> planar_;
};

// R_IB = Rz(psi) Ry(theta) Rx(phi).
Mat3 rotationZYX(double phi, double theta, double psi);
// w_B = Q(phi, theta) [phi_dot, theta_dot, psi_dot].
Mat3 eulerRateToBodyRate(double phi, double theta);

}  // namespace amsim::sim
