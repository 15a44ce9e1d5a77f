// Seeded random model parameters and states for property tests (deterministic per seed).
#pragma once

#include "control/types.hpp"
#include "sim/model_params.hpp"

#include <random>

namespace amsim::test {

class Random {
 public:
  explicit Random(unsigned seed) : gen_(seed) {}

  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(gen_); }

  Vec3 unitVector() {
    Vec3 v;
    do v = Vec3(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
    while (v.norm() < 0.1 || v.norm() > 1.0);
    return v.normalized();
  }

  // A physically valid principal inertia (triangle inequality holds).
  Vec3 inertia(double scale) {
    const double a = uniform(0.2, 1.0) * scale, b = uniform(0.2, 1.0) * scale;
    const double c = uniform(std::abs(a - b) + 0.01 * scale, a + b);
    return Vec3(a, b, c);
  }

  sim::ModelParams modelParams() {
    sim::ModelParams p;
    p.gravity = uniform(5.0, 12.0);
    p.base_mass = uniform(0.5, 4.0);
    p.base_inertia = inertia(1.0);
    p.mount_offset = Vec3(uniform(-0.1, 0.1), uniform(-0.1, 0.1), uniform(-0.1, 0.1));
    p.joint_axes = {unitVector(), unitVector()};
    for (auto& link : p.links) {
      link.mass = uniform(0.02, 0.8);
      link.length = uniform(0.05, 0.6);
      link.inertia = inertia(0.01);
      link.com_fraction = uniform(0.2, 0.8);
    }
    return p;
  }

  // Away from the Euler-angle singularity at theta = +-pi/2.
  Vec8 positions() {
    Vec8 xi;
    for (int i = 0; i < 3; ++i) xi[i] = uniform(-3, 3);
    xi[3] = uniform(-1.2, 1.2);
    xi[4] = uniform(-1.2, 1.2);
    xi[5] = uniform(-3.1, 3.1);
    xi[6] = uniform(-3.1, 3.1);
    xi[7] = uniform(-3.1, 3.1);
    return xi;
  }

  Vec8 velocities(double scale = 2.0) {
    Vec8 v;
    for (int i = 0; i < kDof; ++i) v[i] = uniform(-scale, scale);
    return v;
  }

 private:
  std::mt19937_64 gen_;
};

}  // namespace amsim::test
