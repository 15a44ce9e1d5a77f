#include "sim/planar_arm.hpp"

#include "sim/base_kinematics.hpp"

#include <Eigen/Geometry>

#include <cmath>

namespace amsim::sim::detail {

namespace {

// A diagonal inertia diag(Ix, Iy, Iz) turned by th about y: only xx, zz, xz (= zx) and yy
// are non-zero.
struct InertiaAboutY {
  double xx, zz, xz, yy;

  InertiaAboutY(const Vec3& I, double s, double c)
      : xx(I.x() * c * c + I.z() * s * s),
        zz(I.x() * s * s + I.z() * c * c),
        xz((I.z() - I.x()) * s * c),
        yy(I.y()) {}

  Vec3 operator*(const Vec3& v) const {
    return Vec3(xx * v.x() + xz * v.z(), yy * v.y(), xz * v.x() + zz * v.z());
  }
};

// |c|^2 I - c c': the inertia of a unit point mass at c about the origin.
void addPointInertia(double m, const Vec3& c, Mat3& J) {
  const double xx = c.x() * c.x(), yy = c.y() * c.y(), zz = c.z() * c.z();
  const double xy = c.x() * c.y(), xz = c.x() * c.z(), yz = c.y() * c.z();
  J(0, 0) += m * (yy + zz);
  J(1, 1) += m * (xx + zz);
  J(2, 2) += m * (xx + yy);
  J(0, 1) -= m * xy;
  J(0, 2) -= m * xz;
  J(1, 2) -= m * yz;
}

}  // namespace

std::optional<PlanarArm> PlanarArm::detect(const ModelParams& p, double total_mass) {
  for (const Vec3& a : p.joint_axes)
    if (a.x() != 0.0 || a.z() != 0.0) return std::nullopt;
  PlanarArm arm;
  for (int i = 0; i < 2; ++i) {
    arm.sign[i] = p.joint_axes[i].y() > 0.0 ? 1.0 : -1.0;
    arm.mass[i] = p.links[i].mass;
    arm.com[i] = p.links[i].com_fraction * p.links[i].length;
    arm.inertia[i] = p.links[i].inertia;
  }
  arm.offset = p.mount_offset;
  arm.length1 = p.links[0].length;
  arm.base_inertia = p.base_inertia;
  arm.gravity = p.gravity;
  arm.total_mass = total_mass;
  return arm;
}

void planarArmTerms(const PlanarArm& arm, const Vec8& xi, const Vec8& xi_dot, ModelTerms& t) {
  baseAttitude(xi, t);
  const double s1 = arm.sign[0], s2 = arm.sign[1];
  const double m1 = arm.mass[0], m2 = arm.mass[1];
  const double L1 = arm.length1, d1 = arm.com[0], d2 = arm.com[1];

  // Link i's absolute angle about y_B and its rate; u_i points along the link (the arm
  // hangs along -z_B at q = 0), t_i = y_B x u_i = d u_i / d th_i.
  const double th1 = s1 * xi[6], th2 = th1 + s2 * xi[7];
  const double om1 = s1 * xi_dot[6], om2 = om1 + s2 * xi_dot[7];
  const double S1 = std::sin(th1), C1 = std::cos(th1);
  const double S2 = std::sin(th2), C2 = std::cos(th2);
  const Vec3 u1(-S1, 0.0, -C1), u2(-S2, 0.0, -C2);
  const Vec3 t1(-C1, 0.0, S1), t2(-C2, 0.0, S2);

  // Centres of mass, their partial velocities d c_i / d q_j, their velocities and
  // velocity-product accelerations relative to the base (centripetal only: both links
  // turn about the same fixed direction, so there is no relative angular bias).
  const Vec3 c[2] = {arm.offset + d1 * u1, arm.offset + L1 * u1 + d2 * u2};
  const Vec3 P10 = (s1 * d1) * t1;
  const Vec3 P20 = s1 * (L1 * t1 + d2 * t2);
  const Vec3 P21 = (s2 * d2) * t2;
  const Vec3 com_vel[2] = {(om1 * d1) * t1, (om1 * L1) * t1 + (om2 * d2) * t2};
  const Vec3 com_acc[2] = {(-om1 * om1 * d1) * u1, (-om1 * om1 * L1) * u1 - (om2 * om2 * d2) * u2};
  const double om[2] = {om1, om2};
  const double m[2] = {m1, m2};
  const InertiaAboutY I[2] = {InertiaAboutY(arm.inertia[0], S1, C1),
                              InertiaAboutY(arm.inertia[1], S2, C2)};

  // --- Mt(q) by blocks.
  const Vec3 first_moment = m1 * c[0] + m2 * c[1];
  t.first_moment = first_moment;
  t.Mt_vw << 0.0, first_moment.z(), -first_moment.y(),  //
      -first_moment.z(), 0.0, first_moment.x(),          //
      first_moment.y(), -first_moment.x(), 0.0;          // -skew(first moment)
  Mat3& Jw = t.Mt_ww;
  Jw.setZero();
  Jw.diagonal() = arm.base_inertia;
  for (int i = 0; i < 2; ++i) {
    addPointInertia(m[i], c[i], Jw);
    Jw(0, 0) += I[i].xx;
    Jw(1, 1) += I[i].yy;
    Jw(2, 2) += I[i].zz;
    Jw(0, 2) += I[i].xz;
  }
  Jw(1, 0) = Jw(0, 1);
  Jw(2, 0) = Jw(0, 2);
  Jw(2, 1) = Jw(1, 2);
  t.Mt_vq.col(0) = m1 * P10 + m2 * P20;
  t.Mt_vq.col(1) = m2 * P21;
  t.Mt_wq.col(0) = m1 * c[0].cross(P10) + m2 * c[1].cross(P20);
  t.Mt_wq.col(1) = m2 * c[1].cross(P21);
  t.Mt_wq(1, 0) += s1 * (I[0].yy + I[1].yy);
  t.Mt_wq(1, 1) += s2 * I[1].yy;
  // t1.t2 = cos(th2 - th1): the arm's inertia depends on q2 only.
  const double cos_rel = C1 * C2 + S1 * S2;
  t.Mt_qq(0, 0) = m1 * d1 * d1 + m2 * (L1 * L1 + d2 * d2 + 2.0 * L1 * d2 * cos_rel) + I[0].yy + I[1].yy;
  t.Mt_qq(1, 0) = s1 * s2 * (m2 * d2 * (L1 * cos_rel + d2) + I[1].yy);
  t.Mt_qq(0, 1) = t.Mt_qq(1, 0);
  t.Mt_qq(1, 1) = m2 * d2 * d2 + I[1].yy;

  // --- Velocity-product forces b. A link's centre of mass accelerates (bias part) by
  // alpha_b x c + 2 w x c_dot + w x (w x c) + c_ddot_rel: the base's -w x v and the
  // w x v of the transport term cancel, so v_B is not needed.
  const Vec3 euler_rate = xi_dot.segment<3>(3);
  const Vec3 w = bodyRate(t, euler_rate);
  const Vec3 alpha_b = baseAlphaBias(t, euler_rate);
  const Vec3 w_cross_y(-w.z(), 0.0, w.x());  // w x y_B
  const Vec3 Hw = arm.base_inertia.cwiseProduct(w);
  t.b_v.setZero();
  t.b_w = arm.base_inertia.cwiseProduct(alpha_b) + w.cross(Hw);
  // Link i's inertia force and torque (bias parts), about its centre of mass.
  Vec3 force[2], torque[2];
  for (int i = 0; i < 2; ++i) {
    const Vec3 acc = alpha_b.cross(c[i]) + 2.0 * w.cross(com_vel[i]) + w.cross(w.cross(c[i])) + com_acc[i];
    Vec3 w_i = w;
    w_i.y() += om[i];
    const Vec3 alpha = alpha_b + om[i] * w_cross_y;  // w x w_i; the arm adds no bias of its own
    force[i] = m[i] * acc;
    torque[i] = I[i] * alpha + w_i.cross(I[i] * w_i);
    t.b_v += force[i];
    t.b_w += c[i].cross(force[i]) + torque[i];
  }
  // Joint j's axis is sign_j y_B, so axis_j . torque is sign_j torque_y.
  t.b_q[0] = P10.dot(force[0]) + P20.dot(force[1]) + s1 * (torque[0].y() + torque[1].y());
  t.b_q[1] = P21.dot(force[1]) + s2 * torque[1].y();

  // --- Generalized gravity force: sum_i m_i c_i x g_B is the first moment x g_B, and
  // sum_i m_i d c_i/d q_j is Mt_vq's column j.
  const Vec3 g_B = gravityInBody(t, arm.gravity);
  t.g_v = arm.total_mass * g_B;
  t.g_w = first_moment.cross(g_B);
  t.g_q[0] = t.Mt_vq.col(0).dot(g_B);
  t.g_q[1] = t.Mt_vq.col(1).dot(g_B);
}

}  // namespace amsim::sim::detail
