// Seeded random model parameters and states for property tests (deterministic per seed).
#pragma once

#include "control/types.hpp"
#include "sim/model_params.hpp"
#include "sim/tree_model.hpp"

#include <Eigen/Geometry>

#include <random>
#include <string>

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

  // The same for 6 + n coordinates.
  VecN positions(int coordinates) {
    VecN xi(coordinates);
    const Vec8 head = positions();
    xi.head<6>() = head.head<6>();
    for (int i = 6; i < coordinates; ++i) xi[i] = uniform(-3.1, 3.1);
    return xi;
  }
  VecN velocities(int coordinates, double scale) {
    VecN v(coordinates);
    for (int i = 0; i < coordinates; ++i) v[i] = uniform(-scale, scale);
    return v;
  }

  Mat3 rotation() {
    Eigen::Quaterniond q(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
    if (q.norm() < 0.1) q = Eigen::Quaterniond::Identity();
    return q.normalized().toRotationMatrix();
  }

  // A full inertia tensor: a valid principal inertia in randomly turned axes.
  Mat3 inertiaTensor(double scale) {
    const Mat3 R = rotation();
    return R * inertia(scale).asDiagonal() * R.transpose();
  }

  // A random body of a tree (mass, centre of mass, full inertia; joint `type` with a random
  // axis and origin under `parent`).
  sim::TreeBody body(int parent, sim::JointType type, const std::string& name) {
    sim::TreeBody b;
    b.name = name;
    b.joint_name = "j_" + name;
    b.parent = parent;
    b.joint = type;
    b.axis = unitVector() * uniform(0.5, 2.0);  // the model normalizes
    b.origin_translation = Vec3(uniform(-0.2, 0.2), uniform(-0.2, 0.2), uniform(-0.3, 0.05));
    b.origin_rotation = rotation();
    b.mass = uniform(0.02, 0.6);
    b.com = Vec3(uniform(-0.1, 0.1), uniform(-0.1, 0.1), uniform(-0.15, 0.0));
    b.inertia = inertiaTensor(0.005);
    return b;
  }

  // A multirotor with `arms` serial arms of 1 to max_joints moving joints each (random
  // axes, offsets, full inertias; some prismatic joints when `prismatic`), plus a fixed
  // link on some bodies when `fixed_links`. Bodies in depth-first order.
  sim::RigidBodyTree tree(int arms, int max_joints, bool prismatic = true, bool fixed_links = true) {
    sim::RigidBodyTree t;
    t.gravity = uniform(5.0, 12.0);
    sim::TreeBody root;
    root.name = "base";
    root.mass = uniform(0.5, 4.0);
    root.com = Vec3(uniform(-0.05, 0.05), uniform(-0.05, 0.05), uniform(-0.05, 0.05));
    root.inertia = inertiaTensor(0.5);
    t.bodies.push_back(root);
    for (int a = 0; a < arms; ++a) {
      const int joints = 1 + static_cast<int>(uniform(0.0, max_joints - 1e-9));
      int parent = 0;
      for (int j = 0; j < joints; ++j) {
        const bool slide = prismatic && uniform(0.0, 1.0) < 0.2;
        std::string name = "a";
        name += std::to_string(a);
        name += "_l";
        name += std::to_string(j);
        t.bodies.push_back(body(parent, slide ? sim::JointType::kPrismatic : sim::JointType::kRevolute, name));
        parent = static_cast<int>(t.bodies.size()) - 1;
        if (fixed_links && uniform(0.0, 1.0) < 0.3)
          t.bodies.push_back(body(parent, sim::JointType::kFixed, name + "_fixed"));
      }
    }
    return t;
  }

 private:
  std::mt19937_64 gen_;
};

}  // namespace amsim::test
