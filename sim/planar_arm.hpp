// The model terms for a planar arm: both joint axes along +-y_B (the default and the
// paper's geometry). The links then turn about y_B by absolute angles th1 = s1 q1 and
// th2 = th1 + s2 q2 (s_i the axis' sign), so the arm's kinematics, the link inertias in
// base axes (rotations of a diagonal inertia about y) and the velocity-product terms have
// short closed forms: no Rodrigues rotations, no 3x3 products, and several cross products
// of the general path vanish (the arm's relative angular velocities are parallel). The
// results equal the general path's (sim/model.cpp) up to rounding; tests/test_model.cpp
// compares the two. Internal to the model.
#pragma once

#include "sim/core/types.hpp"
#include "sim/model_params.hpp"

#include <optional>

namespace amsim::sim {
struct ModelTerms;
}

namespace amsim::sim::detail {

struct PlanarArm {
  double sign[2];    // joint axis i = sign[i] * y_B
  Vec3 offset;       // joint 1 in the base frame
  double mass[2];
  double length1;    // joint 1 to joint 2
  double com[2];     // joint i to link i's centre of mass
  Vec3 inertia[2];   // diag(Ix, Iy, Iz) of each link in its own frame
  Vec3 base_inertia;
  double gravity;
  double total_mass;

  // The planar arm of `p` (validated, axes normalized), or nothing when an axis has an x
  // or z component.
  static std::optional<PlanarArm> detect(const ModelParams& p, double total_mass);
};

void planarArmTerms(const PlanarArm& arm, const Vec8& xi, const Vec8& xi_dot, ModelTerms& t);

}  // namespace amsim::sim::detail
