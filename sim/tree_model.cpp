#include "sim/tree_model.hpp"

#include "sim/base_kinematics.hpp"
#include "sim/core/error.hpp"
#include "sim/rotation_math.hpp"

#include <Eigen/Geometry>

#include <cassert>
#include <cmath>
#include <limits>

namespace amsim::sim {

using detail::axisRotation;
using detail::skew;

namespace {

constexpr int kMaxSchur = 3 + kMaxArmJoints;

// One body at one state. Spatial vectors are pairs of 3-vectors in the body's own frame,
// at its origin: motion (w, v), force (n, f); a spatial inertia is (mass, first moment h =
// mass * com, rotational inertia about the origin), so that I (w, v) = (I_o w + h x v,
// mass v - h x w).
struct BodyState {
  Mat3 R;          // the body's axes in its parent's frame
  Vec3 p;          // the body's origin in its parent's frame
  Vec3 w, v;       // velocity
  Vec3 aw, av;     // bias acceleration (the acceleration at xi_ddot = 0)
  Vec3 n, f;       // after the backward pass: the force the subtree needs, at this origin
  Vec3 g;          // gravity in the body's axes
  double mass_c;   // the composite body of the subtree (after the backward pass)
  Vec3 h_c;
  Mat3 I_c;
};

// The Cholesky factor of the (3 + n) x (3 + n) Schur complement, lower triangle.
struct SchurFactor {
  int size = 0;
  Eigen::Matrix<double, kMaxSchur, kMaxSchur> L;
  std::array<double, kMaxSchur> inv_diag;
  int failed_pivot = -1;  // the first column that is not positive, or -1
};

// Factors the lower triangle of S(0..k-1, 0..k-1) in place into f.L.
bool factorLower(const Eigen::Matrix<double, kMaxSchur, kMaxSchur>& S, int k, SchurFactor& f) {
  f.size = k;
  f.failed_pivot = -1;
  for (int j = 0; j < k; ++j) {
    double d = S(j, j);
    for (int c = 0; c < j; ++c) d -= f.L(j, c) * f.L(j, c);
    if (!(d > 0.0)) {
      f.failed_pivot = j;
      return false;
    }
    const double l = std::sqrt(d);
    f.L(j, j) = l;
    f.inv_diag[j] = 1.0 / l;
    for (int i = j + 1; i < k; ++i) {
      double s = S(i, j);
      for (int c = 0; c < j; ++c) s -= f.L(i, c) * f.L(j, c);
      f.L(i, j) = s * f.inv_diag[j];
    }
  }
  return true;
}

void solveLower(const SchurFactor& f, std::array<double, kMaxSchur>& x) {
  const int k = f.size;
  for (int i = 0; i < k; ++i) {
    double s = x[i];
    for (int c = 0; c < i; ++c) s -= f.L(i, c) * x[c];
    x[i] = s * f.inv_diag[i];
  }
  for (int i = k - 1; i >= 0; --i) {
    double s = x[i];
    for (int c = i + 1; c < k; ++c) s -= f.L(c, i) * x[c];
    x[i] = s * f.inv_diag[i];
  }
}

// The lower triangle of S = Mt_rest - B' B / m, B = [-skew(h), Mt_vq]: Mt with its
// translational block (m I) eliminated.
void schurComplement(const TreeTerms& t, Eigen::Matrix<double, kMaxSchur, kMaxSchur>& S) {
  const double inv_m = 1.0 / t.mass;
  const Vec3& h = t.first_moment;
  const double hh = h.squaredNorm();
  for (int j = 0; j < 3; ++j)
    for (int i = j; i < 3; ++i) S(i, j) = t.Mt_ww(i, j) - inv_m * ((i == j ? hh : 0.0) - h[i] * h[j]);
  for (int a = 0; a < t.n; ++a) {
    const Vec3 cross = h.cross(t.Mt_vq[a]);
    for (int j = 0; j < 3; ++j) S(3 + a, j) = t.Mt_wq[a][j] - inv_m * cross[j];
    for (int b = 0; b <= a; ++b) S(3 + a, 3 + b) = t.Mt_qq(a, b) - inv_m * t.Mt_vq[a].dot(t.Mt_vq[b]);
  }
}

// Rotational inertia about the origin of a frame in which the body (mass, first moment h
// in these axes, inertia I about its own origin, in these axes) has its origin at p.
Mat3 shiftedInertia(const Mat3& I, double mass, const Vec3& h, const Vec3& p) {
  Mat3 out = I + mass * (p.squaredNorm() * Mat3::Identity() - p * p.transpose()) - p * h.transpose() -
             h * p.transpose();
  out.diagonal().array() += 2.0 * p.dot(h);
  return out;
}

}  // namespace

TreeModel::TreeModel(const RigidBodyTree& tree) : tree_(mergeFixedJoints(tree)) {
  n_ = static_cast<int>(tree_.bodies.size()) - 1;
  for (int i = 0; i <= n_; ++i) {
    const TreeBody& t = tree_.bodies[i];
    Body& b = bodies_[i];
    b.parent = t.parent;
    b.prismatic = t.joint == JointType::kPrismatic;
    b.axis = t.axis;
    b.origin_translation = t.origin_translation;
    b.origin_rotation = t.origin_rotation;
    b.origin_is_identity = t.origin_rotation == Mat3::Identity();
    b.mass = t.mass;
    b.first_moment = t.mass * t.com;
    b.inertia_origin = t.inertia + t.mass * (t.com.squaredNorm() * Mat3::Identity() - t.com * t.com.transpose());
    total_mass_ += t.mass;
  }
  // Every arm coordinate must move something: M positive definite at xi = 0.
  const VecN zero = VecN::Zero(coordinates());
  TreeTerms terms;
  computeTerms(zero, zero, terms);
  Eigen::Matrix<double, kMaxSchur, kMaxSchur> S;
  schurComplement(terms, S);
  SchurFactor f;
  if (!factorLower(S, 3 + n_, f)) {
    const int k = f.failed_pivot - 3;
    if (k < 0)
      throw rangeError("bodies.0.inertia", "the tree's rotational inertia about the root is singular");
    const TreeBody& b = tree_.bodies[k + 1];
    throw rangeError("bodies." + std::to_string(k + 1),
                     "joint '" + b.joint_name + "' (body '" + b.name +
                         "') moves no mass or inertia that the joints before it do not: M is singular");
  }
}

std::vector<std::string> TreeModel::coordinateNames() const {
  std::vector<std::string> names = {"x", "y", "z", "phi", "theta", "psi"};
  for (int i = 1; i <= n_; ++i) names.push_back(tree_.bodies[i].joint_name);
  return names;
}

namespace {

template <class Body>
void jointTransform(const Body& b, double q, Mat3& R, Vec3& p) {
  if (b.prismatic) {
    R = b.origin_rotation;
    p = b.origin_translation + b.origin_rotation * (b.axis * q);
  } else {
    const Mat3 Rq = axisRotation(b.axis, std::cos(q), std::sin(q));
    if (b.origin_is_identity)
      R = Rq;
    else
      R = b.origin_rotation * Rq;
    p = b.origin_translation;
  }
}

}  // namespace

void TreeModel::computeTerms(const VecN& xi, const VecN& xi_dot, TreeTerms& t) const {
  assert(xi.size() == coordinates() && xi_dot.size() == coordinates());
  const int n = n_;
  t.n = n;
  t.cf = std::cos(xi[3]), t.sf = std::sin(xi[3]);
  t.ct = std::cos(xi[4]), t.st = std::sin(xi[4]);
  t.R = detail::rotationZYXFromTrig(t.cf, t.sf, t.ct, t.st, std::cos(xi[5]), std::sin(xi[5]));
  t.Q = detail::eulerRateToBodyRateFromTrig(t.cf, t.sf, t.ct, t.st);
  const detail::AttitudeTrig trig{t.sf, t.cf, t.st, t.ct};

  std::array<BodyState, kMaxBodies> s;
  // The root: nu's velocity and its bias acceleration J_dot xi_dot = (-w x v, Q_dot Phi_dot).
  {
    BodyState& r = s[0];
    const Vec3 euler_rate = xi_dot.segment<3>(3);
    r.v = t.R.transpose() * xi_dot.head<3>();
    r.w = detail::bodyRate(trig, euler_rate);
    r.av = -r.w.cross(r.v);
    r.aw = detail::baseAlphaBias(trig, euler_rate);
    r.g = -tree_.gravity * t.R.row(2).transpose();
  }
  // Forward: velocities, bias accelerations, each body's own inertia force.
  for (int i = 0; i <= n; ++i) {
    const Body& b = bodies_[i];
    BodyState& k = s[i];
    if (i > 0) {
      const BodyState& P = s[b.parent];
      const double qd = xi_dot[5 + i];
      jointTransform(b, xi[5 + i], k.R, k.p);
      const Mat3 Rt = k.R.transpose();
      k.w = Rt * P.w;
      k.v = Rt * (P.v + P.w.cross(k.p));
      k.aw = Rt * P.aw;
      k.av = Rt * (P.av + P.aw.cross(k.p));
      k.g = Rt * P.g;
      const Vec3 sq = b.axis * qd;  // the joint's velocity S q_dot (its angular or linear part)
      if (b.prismatic) {
        k.v += sq;
        k.av += k.w.cross(sq);  // crm(w, v) (0, sq) = (0, w x sq)
      } else {
        k.w += sq;
        k.aw += k.w.cross(sq);  // crm(w, v) (sq, 0) = (w x sq, v x sq)
        k.av += k.v.cross(sq);
      }
    }
    const Vec3& h = b.first_moment;
    const Mat3& I = b.inertia_origin;
    // f = I a + v x* I v.
    const Vec3 mom_n = I * k.w + h.cross(k.v);
    const Vec3 mom_f = b.mass * k.v - h.cross(k.w);
    k.n = I * k.aw + h.cross(k.av) + k.w.cross(mom_n) + k.v.cross(mom_f);
    k.f = b.mass * k.av - h.cross(k.aw) + k.w.cross(mom_f);
    k.mass_c = b.mass;
    k.h_c = h;
    k.I_c = I;
  }
  // Backward: joint forces, gravity, composite inertias.
  for (int i = n; i >= 1; --i) {
    const Body& b = bodies_[i];
    const BodyState& k = s[i];
    BodyState& P = s[b.parent];
    if (b.prismatic) {
      t.b_q[i - 1] = b.axis.dot(k.f);
      t.g_q[i - 1] = k.mass_c * b.axis.dot(k.g);
    } else {
      t.b_q[i - 1] = b.axis.dot(k.n);
      t.g_q[i - 1] = b.axis.dot(k.h_c.cross(k.g));
    }
    const Vec3 f_p = k.R * k.f;
    P.f += f_p;
    P.n += k.R * k.n + k.p.cross(f_p);
    const Vec3 h_r = k.R * k.h_c;
    P.I_c += shiftedInertia(k.R * k.I_c * k.R.transpose(), k.mass_c, h_r, k.p);
    P.h_c += h_r + k.mass_c * k.p;
    P.mass_c += k.mass_c;
  }
  // The composite rigid body algorithm: column j of Mt is the force that the subtree of
  // body j needs for a unit acceleration of joint j, carried up to the root.
  t.Mt_qq.topLeftCorner(n, n).setZero();
  for (int j = 1; j <= n; ++j) {
    const Body& b = bodies_[j];
    const BodyState& k = s[j];
    Vec3 fn, ff;
    if (b.prismatic) {
      fn = k.h_c.cross(b.axis);
      ff = k.mass_c * b.axis;
      t.Mt_qq(j - 1, j - 1) = b.axis.dot(ff);
    } else {
      fn = k.I_c * b.axis;
      ff = b.axis.cross(k.h_c);
      t.Mt_qq(j - 1, j - 1) = b.axis.dot(fn);
    }
    for (int c = j;;) {
      const BodyState& kc = s[c];
      ff = kc.R * ff;
      fn = kc.R * fn + kc.p.cross(ff);
      c = bodies_[c].parent;
      if (c == 0) break;
      const Body& bc = bodies_[c];
      const double m = bc.prismatic ? bc.axis.dot(ff) : bc.axis.dot(fn);
      t.Mt_qq(c - 1, j - 1) = m;
      t.Mt_qq(j - 1, c - 1) = m;
    }
    t.Mt_vq[j - 1] = ff;
    t.Mt_wq[j - 1] = fn;
  }
  const BodyState& r = s[0];
  t.mass = r.mass_c;
  t.first_moment = r.h_c;
  t.Mt_ww = r.I_c;
  t.b_v = r.f;
  t.b_w = r.n;
  t.g_v = r.mass_c * r.g;
  t.g_w = r.h_c.cross(r.g);
}

void TreeModel::dynamics(const TreeTerms& t, TreeDynamics& out) const {
  const int n = t.n, N = 6 + n;
  const Mat3& R = t.R;
  const Mat3& Q = t.Q;
  MatN& M = out.M;
  M.resize(N, N);
  M.block<3, 3>(0, 0) = t.mass * Mat3::Identity();
  M.block<3, 3>(0, 3) = R * (-skew(t.first_moment)) * Q;
  M.block<3, 3>(3, 3) = Q.transpose() * t.Mt_ww * Q;
  for (int j = 0; j < n; ++j) {
    M.block<3, 1>(0, 6 + j) = R * t.Mt_vq[j];
    M.block<3, 1>(3, 6 + j) = Q.transpose() * t.Mt_wq[j];
  }
  M.bottomRightCorner(n, n) = t.Mt_qq.topLeftCorner(n, n);
  M.block<3, 3>(3, 0) = M.block<3, 3>(0, 3).transpose();
  M.bottomLeftCorner(n, 6) = M.topRightCorner(6, n).transpose();

  out.C_xidot.resize(N);
  out.G.resize(N);
  out.C_xidot.head<3>() = R * t.b_v;
  out.C_xidot.segment<3>(3) = Q.transpose() * t.b_w;
  out.G.head<3>() = -(R * t.g_v);
  out.G.segment<3>(3) = -(Q.transpose() * t.g_w);
  for (int j = 0; j < n; ++j) {
    out.C_xidot[6 + j] = t.b_q[j];
    out.G[6 + j] = -t.g_q[j];
  }
}

void TreeModel::evaluate(const VecN& xi, const VecN& xi_dot, TreeDynamics& out) const {
  TreeTerms t;
  computeTerms(xi, xi_dot, t);
  dynamics(t, out);
}

// M xi_ddot = F - C xi_dot - G with M = J' Mt J, C xi_dot = J' b, G = -J' g_nu:
//   Mt (J xi_ddot) = J^-T F + g_nu - b,
// solved with Mt's translational block (mass I) eliminated.
void TreeModel::forwardDynamics(const TreeTerms& t, const VecN& force, VecN& xi_ddot) const {
  solve(t, force, true, xi_ddot);
}

void TreeModel::solveInertia(const TreeTerms& t, const VecN& rhs, VecN& x) const { solve(t, rhs, false, x); }

void TreeModel::solve(const TreeTerms& t, const VecN& force, bool with_bias, VecN& xi_ddot) const {
  const int n = t.n, k = 3 + n;
  xi_ddot.resize(6 + n);
  Eigen::Matrix<double, kMaxSchur, kMaxSchur> S;
  schurComplement(t, S);
  SchurFactor f;
  if (!factorLower(S, k, f)) {
    xi_ddot.setConstant(std::numeric_limits<double>::quiet_NaN());
    return;
  }
  const double inv_m = 1.0 / t.mass;
  const Vec3& h = t.first_moment;
  const double sf = t.sf, cf = t.cf, tt = t.st / t.ct, sec = 1.0 / t.ct;
  Mat3 Q_inv;
  Q_inv << 1.0, sf * tt, cf * tt, 0.0, cf, -sf, 0.0, sf * sec, cf * sec;
  // with_bias: the right side J^-T F + g_nu - b; without, J^-T F alone (x = M^-1 F).
  Vec3 r_v = t.R.transpose() * force.head<3>();
  Vec3 r_w = Q_inv.transpose() * force.segment<3>(3);
  if (with_bias) {
    r_v += t.g_v;
    r_v -= t.b_v;
    r_w += t.g_w;
    r_w -= t.b_w;
  }
  r_w -= inv_m * h.cross(r_v);
  std::array<double, kMaxSchur> x;
  for (int i = 0; i < 3; ++i) x[i] = r_w[i];
  for (int a = 0; a < n; ++a) {
    double q = force[6 + a];
    if (with_bias) q = q + t.g_q[a] - t.b_q[a];
    x[3 + a] = q - inv_m * t.Mt_vq[a].dot(r_v);
  }
  solveLower(f, x);
  const Vec3 a_w(x[0], x[1], x[2]);
  Vec3 a_v = r_v + h.cross(a_w);
  for (int a = 0; a < n; ++a) a_v -= t.Mt_vq[a] * x[3 + a];
  a_v *= inv_m;
  xi_ddot.head<3>() = t.R * a_v;
  xi_ddot.segment<3>(3) = Q_inv * a_w;
  for (int a = 0; a < n; ++a) xi_ddot[6 + a] = x[3 + a];
}

void TreeModel::forwardDynamics(const VecN& xi, const VecN& xi_dot, const VecN& force, VecN& xi_ddot) const {
  TreeTerms t;
  computeTerms(xi, xi_dot, t);
  forwardDynamics(t, force, xi_ddot);
}

void TreeModel::poses(const VecN& xi, TreePoses& out) const {
  out.bodies = n_ + 1;
  out.position[0] = xi.head<3>();
  out.rotation[0] = rotationZYX(xi[3], xi[4], xi[5]);
  for (int i = 1; i <= n_; ++i) {
    const Body& b = bodies_[i];
    Mat3 R;
    Vec3 p;
    jointTransform(b, xi[5 + i], R, p);
    out.position[i] = out.position[b.parent] + out.rotation[b.parent] * p;
    out.rotation[i] = out.rotation[b.parent] * R;
  }
}

double TreeModel::kineticEnergy(const VecN& xi, const VecN& xi_dot) const {
  TreeDynamics d;
  evaluate(xi, VecN::Zero(coordinates()), d);
  return 0.5 * xi_dot.dot(d.M * xi_dot);
}

double TreeModel::potentialEnergy(const VecN& xi) const {
  TreePoses p;
  poses(xi, p);
  double height_moment = 0.0;  // sum of m_i z_i
  for (int i = 0; i <= n_; ++i)
    height_moment += bodies_[i].mass * p.position[i].z() + p.rotation[i].row(2).dot(bodies_[i].first_moment);
  return tree_.gravity * height_moment;
}

}  // namespace amsim::sim
