#include "sim/rigid_body_tree.hpp"

#include "sim/core/error.hpp"

#include <Eigen/Eigenvalues>

#include <cmath>
#include <set>

namespace amsim::sim {

namespace {

std::string bodyPath(int i) { return "bodies." + std::to_string(i); }

std::string bodyLabel(const TreeBody& b, int i) {
  return "body " + std::to_string(i) + (b.name.empty() ? "" : " ('" + b.name + "')");
}

bool finite(const Vec3& v) { return v.allFinite(); }
bool finite(const Mat3& m) { return m.allFinite(); }

}  // namespace

void validateTree(const RigidBodyTree& tree) {
  if (!std::isfinite(tree.gravity) || tree.gravity < 0.0)
    throw rangeError("gravity", "gravity must be finite and >= 0");
  if (tree.bodies.empty()) throw rangeError("bodies", "a tree needs a root body (the multirotor's base)");
  const int count = static_cast<int>(tree.bodies.size());
  std::set<std::string> joint_names;
  int moving = 0;
  for (int i = 0; i < count; ++i) {
    const TreeBody& b = tree.bodies[i];
    const std::string path = bodyPath(i);
    const std::string label = bodyLabel(b, i);
    if (i == 0) {
      if (b.parent != -1) throw rangeError(path + ".parent", label + ": the root has no parent (-1)");
    } else {
      if (b.parent < 0 || b.parent >= i)
        throw rangeError(path + ".parent", label + ": the parent must be a body listed before it (0.." +
                                               std::to_string(i - 1) + "), got " + std::to_string(b.parent));
      if (!finite(b.origin_translation))
        throw rangeError(path + ".origin_translation", label + ": the joint origin must be finite");
      const Mat3& R = b.origin_rotation;
      if (!finite(R) || (R.transpose() * R - Mat3::Identity()).norm() > 1e-9 || R.determinant() < 0.0)
        throw rangeError(path + ".origin_rotation", label + ": the joint origin's rotation is not a rotation matrix");
      if (b.joint != JointType::kFixed) {
        ++moving;
        if (!finite(b.axis) || !(b.axis.norm() > 1e-12))
          throw rangeError(path + ".axis", label + ": joint '" + b.joint_name + "' needs a finite non-zero axis");
        if (!joint_names.insert(b.joint_name).second)
          throw rangeError(path + ".joint_name", label + ": joint name '" + b.joint_name + "' is used twice");
      }
    }
    if (!std::isfinite(b.mass) || b.mass < 0.0)
      throw rangeError(path + ".mass", label + ": mass must be finite and >= 0, got " + std::to_string(b.mass));
    if (!finite(b.com)) throw rangeError(path + ".com", label + ": the centre of mass must be finite");
    const Mat3& I = b.inertia;
    if (!finite(I)) throw rangeError(path + ".inertia", label + ": the inertia must be finite");
    const double scale = std::max(I.cwiseAbs().maxCoeff(), 1e-300);
    if ((I - I.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale)
      throw rangeError(path + ".inertia", label + ": the inertia tensor must be symmetric");
    const Vec3 eig = Eigen::SelfAdjointEigenSolver<Mat3>(I, Eigen::EigenvaluesOnly).eigenvalues();
    if (eig.minCoeff() < -1e-12 * scale)
      throw rangeError(path + ".inertia", label + ": the inertia tensor must be positive semi-definite");
    if (i == 0) {
      if (!(b.mass > 0.0)) throw rangeError(path + ".mass", label + ": the root (the multirotor) needs a mass > 0");
      if (!(eig.minCoeff() > 0.0))
        throw rangeError(path + ".inertia", label + ": the root (the multirotor) needs a positive definite inertia");
    }
  }
  if (moving > kMaxArmJoints)
    throw rangeError("bodies", "the tree has " + std::to_string(moving) + " moving joints; at most " +
                                   std::to_string(kMaxArmJoints) + " are supported");
}

int movingJointCount(const RigidBodyTree& tree) {
  int n = 0;
  for (std::size_t i = 1; i < tree.bodies.size(); ++i) n += tree.bodies[i].joint != JointType::kFixed;
  return n;
}

RigidBodyTree mergeFixedJoints(const RigidBodyTree& tree) {
  validateTree(tree);
  const int count = static_cast<int>(tree.bodies.size());
  // Where each source body ends up: a body of the result and its pose in that body's frame.
  std::vector<int> target(count, -1);
  std::vector<Mat3> rot(count, Mat3::Identity());
  std::vector<Vec3> pos(count, Vec3::Zero());
  RigidBodyTree out;
  out.gravity = tree.gravity;
  for (int i = 0; i < count; ++i) {
    TreeBody b = tree.bodies[i];
    b.fixed_frames.clear();
    if (i > 0) {
      // The joint origin, re-expressed in the frame of the body the parent became part of.
      const int p = b.parent;
      b.parent = target[p];
      b.origin_translation = pos[p] + rot[p] * tree.bodies[i].origin_translation;
      b.origin_rotation = rot[p] * tree.bodies[i].origin_rotation;
    }
    if (i > 0 && b.joint == JointType::kFixed) {
      // Fold body i into out.bodies[b.parent] at pose (origin_rotation, origin_translation).
      TreeBody& host = out.bodies[b.parent];
      const Mat3& R = b.origin_rotation;
      const Vec3 com_i = b.origin_translation + R * b.com;
      const double m = host.mass + b.mass;
      const Vec3 com = m > 0.0 ? Vec3((host.mass * host.com + b.mass * com_i) / m) : host.com;
      // Parallel axes: I_about_c = I_com + m (|d|^2 1 - d d'), d = com_self - c.
      auto shifted = [&](double mass, const Vec3& d) {
        return Mat3(mass * (d.squaredNorm() * Mat3::Identity() - d * d.transpose()));
      };
      Mat3 I = host.inertia + shifted(host.mass, host.com - com) + R * b.inertia * R.transpose() +
               shifted(b.mass, com_i - com);
      I = 0.5 * (I + I.transpose());
      host.mass = m;
      host.com = com;
      host.inertia = I;
      host.fixed_frames.push_back(FixedFrame{b.name, b.origin_translation, R});
      for (FixedFrame f : tree.bodies[i].fixed_frames) {
        f.translation = b.origin_translation + R * f.translation;
        f.rotation = R * f.rotation;
        host.fixed_frames.push_back(std::move(f));
      }
      target[i] = b.parent;
      rot[i] = R;
      pos[i] = b.origin_translation;
      continue;
    }
    if (i > 0) b.axis.normalize();
    b.fixed_frames = tree.bodies[i].fixed_frames;
    target[i] = static_cast<int>(out.bodies.size());
    out.bodies.push_back(std::move(b));
  }
  return out;
}

RigidBodyTree treeFromParams(const ModelParams& p) {
  RigidBodyTree t;
  t.gravity = p.gravity;
  TreeBody base;
  base.name = "base";
  base.mass = p.base_mass;
  base.inertia = p.base_inertia.asDiagonal();
  t.bodies.push_back(base);
  for (int i = 0; i < 2; ++i) {
    const LinkParams& l = p.links[i];
    TreeBody b;
    b.name = i == 0 ? "link1" : "link2";
    b.joint_name = i == 0 ? "q1" : "q2";
    b.parent = i;
    b.joint = JointType::kRevolute;
    const double n = p.joint_axes[i].norm();
    b.axis = n > 0.0 ? Vec3(p.joint_axes[i] / n) : p.joint_axes[i];
    b.origin_translation = i == 0 ? p.mount_offset : Vec3(0.0, 0.0, -p.links[0].length);
    b.mass = l.mass;
    b.com = Vec3(0.0, 0.0, -(l.com_fraction * l.length));
    b.inertia = l.inertia.asDiagonal();
    t.bodies.push_back(b);
  }
  return t;
}

namespace {

bool diagonal(const Mat3& m) {
  return m(0, 1) == 0.0 && m(0, 2) == 0.0 && m(1, 0) == 0.0 && m(1, 2) == 0.0 && m(2, 0) == 0.0 && m(2, 1) == 0.0;
}

// (0, 0, -d) with d >= 0: d; else a negative value.
double downDistance(const Vec3& v) {
  if (v.x() != 0.0 || v.y() != 0.0 || !(v.z() <= 0.0)) return -1.0;
  return -v.z();
}

}  // namespace

std::optional<ModelParams> paramsFromTree(const RigidBodyTree& tree, std::string* why) {
  auto no = [&](const std::string& reason) -> std::optional<ModelParams> {
    if (why) *why = reason;
    return std::nullopt;
  };
  const RigidBodyTree t = mergeFixedJoints(tree);
  const int n = movingJointCount(t);
  if (n != 2) return no(std::to_string(n) + " arm coordinate" + (n == 1 ? "" : "s") + ", not 2");
  const TreeBody& base = t.bodies[0];
  const TreeBody& l1 = t.bodies[1];
  const TreeBody& l2 = t.bodies[2];
  if (l1.parent != 0 || l2.parent != 1) return no("the two joints are not one chain from the base");
  if (l1.joint != JointType::kRevolute || l2.joint != JointType::kRevolute) return no("a joint is prismatic");
  if (!base.com.isZero(0.0)) return no("the base's centre of mass is not at its frame's origin");
  if (!diagonal(base.inertia) || !diagonal(l1.inertia) || !diagonal(l2.inertia))
    return no("an inertia is not diagonal in its body's axes");
  if (l1.origin_rotation != Mat3::Identity() || l2.origin_rotation != Mat3::Identity())
    return no("a joint origin is rotated");
  const double length1 = downDistance(l2.origin_translation);
  if (length1 < 0.0) return no("joint 2 is not on link 1's -z axis");
  const double c1 = downDistance(l1.com), c2 = downDistance(l2.com);
  if (c1 < 0.0 || c2 < 0.0) return no("a link's centre of mass is not on its -z axis");
  if (c1 > length1) return no("link 1's centre of mass is beyond joint 2");
  if (length1 == 0.0 && c1 != 0.0) return no("link 1 has no length but an offset centre of mass");

  ModelParams p;
  p.gravity = t.gravity;
  p.base_mass = base.mass;
  p.base_inertia = base.inertia.diagonal();
  p.mount_offset = l1.origin_translation;
  p.joint_axes = {l1.axis, l2.axis};
  // Link 2's length only places its tip (drawing): twice its centre of mass's distance.
  p.links[0] = LinkParams{l1.mass, length1, l1.inertia.diagonal(), length1 > 0.0 ? c1 / length1 : 0.5};
  p.links[1] = LinkParams{l2.mass, 2.0 * c2, l2.inertia.diagonal(), 0.5};
  return p;
}

}  // namespace amsim::sim
