// The base's part of the model terms, shared by the general and the planar arm paths:
// the trigonometry of the Euler angles, R_IB and Q, the body rate and the base's bias
// angular acceleration. Internal to the model (sim/model.cpp, sim/planar_arm.cpp).
#pragma once

#include "sim/model.hpp"

#include <cmath>

namespace amsim::sim::detail {

inline Mat3 rotationZYXFromTrig(double cf, double sf, double ct, double st, double cp, double sp) {
  Mat3 R;
  R << cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf,  //
      sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,   //
      -st, ct * sf, ct * cf;
  return R;
}

inline Mat3 eulerRateToBodyRateFromTrig(double cf, double sf, double ct, double st) {
  Mat3 Q;
  Q << 1.0, 0.0, -st, 0.0, cf, sf * ct, 0.0, -sf, cf * ct;
  return Q;
}

// Fills t's trigonometry, R and Q at the attitude xi[3..5].
inline void baseAttitude(const Vec8& xi, ModelTerms& t) {
  t.cf = std::cos(xi[3]), t.sf = std::sin(xi[3]);
  t.ct = std::cos(xi[4]), t.st = std::sin(xi[4]);
  t.R = rotationZYXFromTrig(t.cf, t.sf, t.ct, t.st, std::cos(xi[5]), std::sin(xi[5]));
  t.Q = eulerRateToBodyRateFromTrig(t.cf, t.sf, t.ct, t.st);
}

// The sines and cosines of phi and theta, for the helpers below.
struct AttitudeTrig {
  double sf, cf, st, ct;
};

// w_B = Q Phi_dot, written out (Q has two zeros and a one).
inline Vec3 bodyRate(const AttitudeTrig& a, const Vec3& euler_rate) {
  const double fd = euler_rate[0], td = euler_rate[1], pd = euler_rate[2];
  return Vec3(fd - a.st * pd, a.cf * td + a.sf * a.ct * pd, -a.sf * td + a.cf * a.ct * pd);
}
inline Vec3 bodyRate(const ModelTerms& t, const Vec3& euler_rate) {
  return bodyRate(AttitudeTrig{t.sf, t.cf, t.st, t.ct}, euler_rate);
}

// Q_dot Phi_dot: the part of w_B_dot that is not Q Phi_ddot.
inline Vec3 baseAlphaBias(const AttitudeTrig& a, const Vec3& euler_rate) {
  const double sf = a.sf, cf = a.cf, st = a.st, ct = a.ct;
  const double fd = euler_rate[0], td = euler_rate[1], pd = euler_rate[2];
  return Vec3(-ct * td * pd,                                          //
              -sf * fd * td + cf * ct * fd * pd - sf * st * td * pd,  //
              -cf * fd * td - sf * ct * fd * pd - cf * st * td * pd);
}
inline Vec3 baseAlphaBias(const ModelTerms& t, const Vec3& euler_rate) {
  return baseAlphaBias(AttitudeTrig{t.sf, t.cf, t.st, t.ct}, euler_rate);
}

// R' (0, 0, -g): gravity in body axes, from R's last row.
inline Vec3 gravityInBody(const ModelTerms& t, double gravity) {
  return -gravity * t.R.row(2).transpose();
}

}  // namespace amsim::sim::detail
