// Small rotation helpers the model and the tree model share: the cross-product matrix and
// the rotation about a unit axis. Internal to sim/.
#pragma once

#include "sim/core/types.hpp"

#include <cmath>

namespace amsim::sim::detail {

// skew(a) b = a x b.
inline Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

// Rotation by angle q about the unit axis a (Rodrigues), from q's cosine and sine.
inline Mat3 axisRotation(const Vec3& a, double c, double s) {
  const double k = 1.0 - c;
  Mat3 R;
  R << c + a.x() * a.x() * k, a.x() * a.y() * k - a.z() * s, a.x() * a.z() * k + a.y() * s,  //
      a.y() * a.x() * k + a.z() * s, c + a.y() * a.y() * k, a.y() * a.z() * k - a.x() * s,   //
      a.z() * a.x() * k - a.y() * s, a.z() * a.y() * k + a.x() * s, c + a.z() * a.z() * k;
  return R;
}

inline Mat3 axisRotation(const Vec3& a, double q) { return axisRotation(a, std::cos(q), std::sin(q)); }

}  // namespace amsim::sim::detail
