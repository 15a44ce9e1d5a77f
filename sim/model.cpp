#include "sim/model.hpp"

#include "sim/base_kinematics.hpp"
#include "sim/core/spd_solve.hpp"
#include "sim/planar_arm.hpp"
#include "sim/rotation_math.hpp"

#include <Eigen/Geometry>

#include <cmath>

namespace amsim::sim {

using detail::axisRotation;
using detail::skew;

namespace {

void requireFinite(const std::string& field, double v) {
  if (!std::isfinite(v)) throw rangeError(field, field + " must be finite");
}
void requirePositive(const std::string& field, double v) {
  requireFinite(field, v);
  if (!(v > 0.0)) throw rangeError(field, field + " must be > 0, got " + std::to_string(v));
}
void requireNonNegative(const std::string& field, double v) {
  requireFinite(field, v);
  if (!(v >= 0.0)) throw rangeError(field, field + " must be >= 0, got " + std::to_string(v));
}

// The arm's kinematics relative to the base frame at joint angles q and rates q_dot:
// positions, the partial velocities of each centre of mass, relative angular velocities,
// and the velocity-product (bias) accelerations with q_ddot = 0.
struct ArmKinematics {
  Vec3 axis[2];          // joint axes in the base frame
  Vec3 origin[2];        // joint axis points in the base frame
  Vec3 com[2];           // link centres of mass c_i
  Vec3 partial[2][2];    // d c_i / d q_j (zero for j > i)
  Mat3 rot[2];           // R_B,link_i
  Vec3 omega[2];         // link angular velocity relative to the base
  Vec3 com_vel[2];       // c_i_dot relative to the base
  Vec3 alpha_bias[2];    // relative angular acceleration at q_ddot = 0
  Vec3 com_acc_bias[2];  // relative acceleration of c_i at q_ddot = 0
};

const Vec3 kDown(0.0, 0.0, -1.0);  // the arm hangs along -z_B at q = 0

void armKinematics(const ModelParams& p, double q1, double q2, ArmKinematics& k) {
  const LinkParams& l1 = p.links[0];
  const LinkParams& l2 = p.links[1];
  k.rot[0] = axisRotation(p.joint_axes[0], q1);
  k.rot[1] = k.rot[0] * axisRotation(p.joint_axes[1], q2);
  k.axis[0] = p.joint_axes[0];
  k.axis[1] = k.rot[0] * p.joint_axes[1];
  const Vec3 dir1 = k.rot[0] * kDown;
  const Vec3 dir2 = k.rot[1] * kDown;
  k.origin[0] = p.mount_offset;
  k.origin[1] = p.mount_offset + l1.length * dir1;
  k.com[0] = p.mount_offset + l1.com_fraction * l1.length * dir1;
  k.com[1] = k.origin[1] + l2.com_fraction * l2.length * dir2;
  k.partial[0][0] = k.axis[0].cross(k.com[0] - k.origin[0]);
  k.partial[0][1].setZero();
  k.partial[1][0] = k.axis[0].cross(k.com[1] - k.origin[0]);
  k.partial[1][1] = k.axis[1].cross(k.com[1] - k.origin[1]);
}

void armRates(double q1_dot, double q2_dot, ArmKinematics& k) {
  k.omega[0] = k.axis[0] * q1_dot;
  k.omega[1] = k.omega[0] + k.axis[1] * q2_dot;
  k.com_vel[0] = k.partial[0][0] * q1_dot;
  k.com_vel[1] = k.partial[1][0] * q1_dot + k.partial[1][1] * q2_dot;
  // Axis 2 turns with link 1; axis 1 is fixed in the base.
  k.alpha_bias[0].setZero();
  k.alpha_bias[1] = k.omega[0].cross(k.axis[1]) * q2_dot;
  const Vec3 r1 = k.com[0] - k.origin[0];
  const Vec3 r12 = k.origin[1] - k.origin[0];
  const Vec3 r2 = k.com[1] - k.origin[1];
  k.com_acc_bias[0] = k.omega[0].cross(k.omega[0].cross(r1));
  k.com_acc_bias[1] = k.omega[0].cross(k.omega[0].cross(r12)) + k.alpha_bias[1].cross(r2) +
                      k.omega[1].cross(k.omega[1].cross(r2));
}

}  // namespace

using detail::eulerRateToBodyRateFromTrig;
using detail::rotationZYXFromTrig;

Mat3 rotationZYX(double phi, double theta, double psi) {
  return rotationZYXFromTrig(std::cos(phi), std::sin(phi), std::cos(theta), std::sin(theta),
                             std::cos(psi), std::sin(psi));
}

Mat3 eulerRateToBodyRate(double phi, double theta) {
  return eulerRateToBodyRateFromTrig(std::cos(phi), std::sin(phi), std::cos(theta), std::sin(theta));
}

Model::Model(const ModelParams& params, ArmPath path) : params_(params) {
  requireNonNegative("gravity", params_.gravity);
  requirePositive("base.mass", params_.base_mass);
  for (int i = 0; i < 3; ++i) {
    requirePositive("base.inertia." + std::to_string(i), params_.base_inertia[i]);
    requireFinite("mount_offset." + std::to_string(i), params_.mount_offset[i]);
  }
  for (int j = 0; j < 2; ++j) {
    const std::string axis = "joint_axes." + std::to_string(j);
    for (int i = 0; i < 3; ++i) requireFinite(axis + "." + std::to_string(i), params_.joint_axes[j][i]);
    const double n = params_.joint_axes[j].norm();
    if (!(n > 1e-9)) throw rangeError(axis, axis + " must be a non-zero vector");
    params_.joint_axes[j] /= n;
    const std::string link = "links." + std::to_string(j);
    const LinkParams& l = params_.links[j];
    requireNonNegative(link + ".mass", l.mass);
    requireNonNegative(link + ".length", l.length);
    for (int i = 0; i < 3; ++i) requireNonNegative(link + ".inertia." + std::to_string(i), l.inertia[i]);
    requireFinite(link + ".com_fraction", l.com_fraction);
    if (l.com_fraction < 0.0 || l.com_fraction > 1.0)
      throw rangeError(link + ".com_fraction", link + ".com_fraction must be in [0, 1], got " +
                                                   std::to_string(l.com_fraction));
  }
  total_mass_ = params_.base_mass + params_.links[0].mass + params_.links[1].mass;
  if (path == ArmPath::kAuto) planar_ = detail::PlanarArm::detect(params_, total_mass_);
}

namespace {

void computeTermsImpl(const ModelParams& p, double total_mass, const Vec8& xi, const Vec8& xi_dot,
                      ModelTerms& t) {
  detail::baseAttitude(xi, t);
  const Mat3& R = t.R;

  ArmKinematics arm;
  armKinematics(p, xi[6], xi[7], arm);
  armRates(xi_dot[6], xi_dot[7], arm);

  const double m[2] = {p.links[0].mass, p.links[1].mass};
  Mat3 I_B[2];  // link inertias about their centres of mass, in base-frame axes
  for (int i = 0; i < 2; ++i)
    I_B[i] = arm.rot[i] * p.links[i].inertia.asDiagonal() * arm.rot[i].transpose();

  // --- Mt(q) by blocks (v, w, q).
  Vec3 first_moment = Vec3::Zero();
  t.Mt_ww = p.base_inertia.asDiagonal();
  t.Mt_vq.setZero();
  t.Mt_wq.setZero();
  t.Mt_qq.setZero();
  for (int i = 0; i < 2; ++i) {
    const Vec3& c = arm.com[i];
    first_moment += m[i] * c;
    t.Mt_ww += m[i] * (c.squaredNorm() * Mat3::Identity() - c * c.transpose()) + I_B[i];
    for (int j = 0; j <= i; ++j) {
      const Vec3& s_ij = arm.partial[i][j];
      t.Mt_vq.col(j) += m[i] * s_ij;
      t.Mt_wq.col(j) += m[i] * c.cross(s_ij) + I_B[i] * arm.axis[j];
      for (int k = 0; k <= j; ++k)
        t.Mt_qq(j, k) += m[i] * s_ij.dot(arm.partial[i][k]) + arm.axis[j].dot(I_B[i] * arm.axis[k]);
    }
  }
  t.Mt_qq(0, 1) = t.Mt_qq(1, 0);
  t.first_moment = first_moment;
  t.Mt_vw = -skew(first_moment);

  // --- Velocity-product forces b.
  const Vec3 v = R.transpose() * xi_dot.head<3>();
  const Vec3 euler_rate = xi_dot.segment<3>(3);
  const Vec3 w = t.Q * euler_rate;
  // nu_dot = J xi_ddot + J_dot xi_dot; the second part is a bias acceleration of the base:
  // d/dt(R') p_dot = -w x v, and Q_dot Phi_dot.
  const double sf = t.sf, cf = t.cf, st = t.st, ct = t.ct;
  const double fd = euler_rate[0], td = euler_rate[1], pd = euler_rate[2];
  const Vec3 base_acc_bias = -w.cross(v);
  const Vec3 base_alpha_bias(-ct * td * pd,                                          //
                             -sf * fd * td + cf * ct * fd * pd - sf * st * td * pd,  //
                             -cf * fd * td - sf * ct * fd * pd - cf * st * td * pd);

  t.b_v.setZero();
  t.b_q.setZero();
  // The base: its centre of mass is the frame origin, so its inertial acceleration bias is
  // base_acc_bias + w x v = 0.
  const Vec3 Hw = p.base_inertia.cwiseProduct(w);
  t.b_w = p.base_inertia.cwiseProduct(base_alpha_bias) + w.cross(Hw);
  for (int i = 0; i < 2; ++i) {
    const Vec3& c = arm.com[i];
    const Vec3 v_i = v + w.cross(c) + arm.com_vel[i];
    const Vec3 w_i = w + arm.omega[i];
    const Vec3 acc = base_acc_bias + base_alpha_bias.cross(c) + w.cross(arm.com_vel[i]) +
                     arm.com_acc_bias[i] + w.cross(v_i);
    const Vec3 alpha = base_alpha_bias + arm.alpha_bias[i] + w.cross(w_i);
    const Vec3 force = m[i] * acc;
    const Vec3 torque = I_B[i] * alpha + w_i.cross(I_B[i] * w_i);
    t.b_v += force;
    t.b_w += c.cross(force) + torque;
    for (int j = 0; j <= i; ++j) t.b_q[j] += arm.partial[i][j].dot(force) + arm.axis[j].dot(torque);
  }

  // --- Generalized gravity force g_nu.
  const Vec3 g_B = R.transpose() * Vec3(0.0, 0.0, -p.gravity);
  t.g_v = total_mass * g_B;
  t.g_w.setZero();
  t.g_q.setZero();
  for (int i = 0; i < 2; ++i) {
    const Vec3 f = m[i] * g_B;
    t.g_w += arm.com[i].cross(f);
    for (int j = 0; j <= i; ++j) t.g_q[j] += arm.partial[i][j].dot(f);
  }
}

}  // namespace

void Model::computeTerms(const Vec8& xi, const Vec8& xi_dot, ModelTerms& terms) const {
  if (planar_)
    detail::planarArmTerms(*planar_, xi, xi_dot, terms);
  else
    computeTermsImpl(params_, total_mass_, xi, xi_dot, terms);
}

void Model::evaluate(const Vec8& xi, const Vec8& xi_dot, Dynamics& out) const {
  ModelTerms t;
  computeTerms(xi, xi_dot, t);
  dynamics(t, out);
}

void Model::forwardDynamics(const Vec8& xi, const Vec8& xi_dot, const Vec8& force, Vec8& xi_ddot) const {
  ModelTerms t;
  computeTerms(xi, xi_dot, t);
  forwardDynamics(t, force, xi_ddot);
}

void Model::dynamics(const ModelTerms& t, Dynamics& out) const {
  const Mat3& R = t.R;
  const Mat3& Q = t.Q;

  // M = J' Mt J.
  Mat8& M = out.M;
  M.block<3, 3>(0, 0) = total_mass_ * Mat3::Identity();
  M.block<3, 3>(0, 3) = R * t.Mt_vw * Q;
  M.block<3, 2>(0, 6) = R * t.Mt_vq;
  M.block<3, 3>(3, 3) = Q.transpose() * t.Mt_ww * Q;
  M.block<3, 2>(3, 6) = Q.transpose() * t.Mt_wq;
  M.block<2, 2>(6, 6) = t.Mt_qq;
  M.block<3, 3>(3, 0) = M.block<3, 3>(0, 3).transpose();
  M.block<2, 3>(6, 0) = M.block<3, 2>(0, 6).transpose();
  M.block<2, 3>(6, 3) = M.block<3, 2>(3, 6).transpose();

  // C xi_dot = J' b and G = -J' g_nu.
  out.C_xidot.head<3>() = R * t.b_v;
  out.C_xidot.segment<3>(3) = Q.transpose() * t.b_w;
  out.C_xidot.tail<2>() = t.b_q;
  out.G.head<3>() = -(R * t.g_v);
  out.G.segment<3>(3) = -(Q.transpose() * t.g_w);
  out.G.tail<2>() = -t.g_q;
}

namespace {

// x = M^-1 y + J^-1 Mt^-1 extra, solved in nu without forming M: M = J' Mt J, so
//   Mt (J x) = J^-T y + extra.
// Mt's translational block is m I, so its Schur complement leaves a 5x5 system:
//   S = Mt_55 - B'B / m,  B = [Mt_vw Mt_vq],  Mt_vw = -skew(c), c the first moment,
// whose products with B are written with cross products (B' x = [c x x; Mt_vq' x]).
void factorInQuasiVelocities(const ModelTerms& t, double total_mass, InertiaFactor& f) {
  const double inv_m = 1.0 / total_mass;
  const double sf = t.sf, cf = t.cf, tt = t.st / t.ct, sec = 1.0 / t.ct;
  f.Q_inv << 1.0, sf * tt, cf * tt, 0.0, cf, -sf, 0.0, sf * sec, cf * sec;
  const Vec3& c = t.first_moment;
  const auto& Mt_vq = t.Mt_vq;
  // The lower triangle of S (all that factorSpd reads). B'B's blocks: skew(c)' skew(c) =
  // |c|^2 I - c c', Mt_vw' Mt_vq = c x Mt_vq, and Mt_vq' Mt_vq.
  Eigen::Matrix<double, 5, 5> S;
  const double cc = c.squaredNorm();
  for (int j = 0; j < 3; ++j)
    for (int i = j; i < 3; ++i) S(i, j) = t.Mt_ww(i, j) - inv_m * ((i == j ? cc : 0.0) - c[i] * c[j]);
  for (int k = 0; k < 2; ++k) {
    const Vec3 cross = c.cross(Mt_vq.col(k));
    for (int j = 0; j < 3; ++j) S(3 + k, j) = t.Mt_wq(j, k) - inv_m * cross[j];
    for (int j = 0; j <= k; ++j) S(3 + k, 3 + j) = t.Mt_qq(k, j) - inv_m * Mt_vq.col(k).dot(Mt_vq.col(j));
  }
  factorSpd<5>(S, f.schur);
}

void solveInQuasiVelocities(const ModelTerms& t, double total_mass, const InertiaFactor& f, const Vec8& y,
                            const Vec3& extra_v, const Vec3& extra_w, const Eigen::Vector2d& extra_q, Vec8& x) {
  const double inv_m = 1.0 / total_mass;
  const Vec3& c = t.first_moment;
  const auto& Mt_vq = t.Mt_vq;
  const Vec3 r_v = t.R.transpose() * y.head<3>() + extra_v;
  Eigen::Matrix<double, 5, 1> r2;
  r2.head<3>() = f.Q_inv.transpose() * y.segment<3>(3) + extra_w - inv_m * c.cross(r_v);
  r2.tail<2>() = y.tail<2>() + extra_q - inv_m * (Mt_vq.transpose() * r_v);
  Eigen::Matrix<double, 5, 1> a2;
  solveFactored<5>(f.schur, r2, a2);
  // a_v = (r_v - B a2) / m with B a2 = -c x a_w + Mt_vq a_q.
  const Vec3 a_w = a2.head<3>();
  const Vec3 a_v = inv_m * (r_v + c.cross(a_w) - Mt_vq * a2.tail<2>());

  x.head<3>() = t.R * a_v;
  x.segment<3>(3) = f.Q_inv * a_w;
  x.tail<2>() = a2.tail<2>();
}

}  // namespace

void Model::factorInertia(const ModelTerms& t, InertiaFactor& factor) const {
  factorInQuasiVelocities(t, total_mass_, factor);
}

// M xi_ddot = F - C xi_dot - G with C xi_dot = J' b and G = -J' g_nu.
void Model::forwardDynamics(const ModelTerms& t, const InertiaFactor& f, const Vec8& force, Vec8& xi_ddot) const {
  solveInQuasiVelocities(t, total_mass_, f, force, t.g_v - t.b_v, t.g_w - t.b_w, t.g_q - t.b_q, xi_ddot);
}

void Model::solveInertia(const ModelTerms& t, const InertiaFactor& f, const Vec8& rhs, Vec8& x) const {
  solveInQuasiVelocities(t, total_mass_, f, rhs, Vec3::Zero(), Vec3::Zero(), Eigen::Vector2d::Zero(), x);
}

void Model::forwardDynamics(const ModelTerms& t, const Vec8& force, Vec8& xi_ddot) const {
  InertiaFactor f;
  factorInertia(t, f);
  forwardDynamics(t, f, force, xi_ddot);
}

void Model::solveInertia(const ModelTerms& t, const Vec8& rhs, Vec8& x) const {
  InertiaFactor f;
  factorInertia(t, f);
  solveInertia(t, f, rhs, x);
}

double Model::kineticEnergy(const Vec8& xi, const Vec8& xi_dot) const {
  Dynamics d;
  evaluate(xi, Vec8::Zero(), d);
  return 0.5 * xi_dot.dot(d.M * xi_dot);
}

double Model::potentialEnergy(const Vec8& xi) const {
  const VehiclePose pose_now = pose(xi);
  return params_.gravity * (params_.base_mass * pose_now.base.z() +
                            params_.links[0].mass * pose_now.link1_com.z() +
                            params_.links[1].mass * pose_now.link2_com.z());
}

VehiclePose Model::pose(const Vec8& xi) const {
  ArmKinematics arm;
  armKinematics(params_, xi[6], xi[7], arm);
  VehiclePose out;
  out.base = xi.head<3>();
  out.R_IB = rotationZYX(xi[3], xi[4], xi[5]);
  out.joint1 = out.base + out.R_IB * arm.origin[0];
  out.joint2 = out.base + out.R_IB * arm.origin[1];
  out.tip = out.joint2 + out.R_IB * arm.rot[1] * (params_.links[1].length * kDown);
  out.link1_com = out.base + out.R_IB * arm.com[0];
  out.link2_com = out.base + out.R_IB * arm.com[1];
  out.R_link1 = out.R_IB * arm.rot[0];
  out.R_link2 = out.R_IB * arm.rot[1];
  return out;
}

}  // namespace amsim::sim
