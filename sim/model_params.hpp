// Physical parameters of the quadrotor with its two-link arm. Defaults are the paper's
// Table 1 (Xu et al. 2023); every value is settable from a scenario.
#pragma once

#include "sim/core/types.hpp"

#include <array>

namespace amsim::sim {

struct LinkParams {
  double mass = 0.05;                       // kg
  double length = 0.015;                    // m, joint to the next joint (or tip)
  Vec3 inertia = Vec3(1.25e-5, 1.25e-5, 0); // kg m^2, diag(Ix, Iy, Iz) about the link's
                                            // centre of mass, in the link's own frame
  double com_fraction = 0.5;                // centre of mass at this fraction of length
};

struct ModelParams {
  double gravity = 9.81;                    // m/s^2, acting along -z of the inertial frame
  double base_mass = 2.0;                   // kg
  Vec3 base_inertia = Vec3(1.24, 1.24, 2.48);  // kg m^2, diag about the base's CoM, body axes
  // Joint 1's position in the body frame (the paper's geometry: at the centre of mass).
  Vec3 mount_offset = Vec3::Zero();
  // Joint axes: joint 1's in the body frame, joint 2's in link 1's frame (both y_B by
  // default: a planar arm). The arm hangs along -z_B at q = 0.
  std::array<Vec3, 2> joint_axes = {Vec3::UnitY(), Vec3::UnitY()};
  std::array<LinkParams, 2> links = {
      LinkParams{0.049, 0.015, Vec3(0.0011, 0.0011, 0.0), 0.5},
      LinkParams{0.05, 0.015, Vec3(0.0000125, 0.0000125, 0.0), 0.5}};
};

// Scales that turn the true model into the nominal one the controllers and the observer
// use: M0 = M_scale M, C0 = C_scale C, G0 = G_scale G (the paper's 20% error: 0.8 each).
struct NominalScales {
  double M_scale = 0.8;
  double C_scale = 0.8;
  double G_scale = 0.8;
};

}  // namespace amsim::sim
