#include "support/mujoco_oracle.hpp"

#include <mujoco/mujoco.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>
#include <unistd.h>

namespace amsim::test {

namespace {

// MuJoCo's qpos order is x, y, z, psi, theta, phi, q1, q2 (the hinges nest as
// Rz Ry Rx); amsim's is x, y, z, phi, theta, psi, q1, q2.
constexpr int kToMujoco[kDof] = {0, 1, 2, 5, 4, 3, 6, 7};

std::string vec(const Vec3& v) {
  std::ostringstream s;
  s.precision(17);
  s << v.x() << ' ' << v.y() << ' ' << v.z();
  return s.str();
}

}  // namespace

std::string MujocoOracle::xml(const sim::ModelParams& p) {
  std::ostringstream s;
  s.precision(17);
  const auto& l1 = p.links[0];
  const auto& l2 = p.links[1];
  s << "<mujoco model='aerial_manipulator'>\n"
    << "  <option gravity='0 0 " << -p.gravity << "' timestep='0.001'/>\n"
    << "  <worldbody>\n"
    << "    <body name='base'>\n"
    << "      <joint name='x' type='slide' axis='1 0 0'/>\n"
    << "      <joint name='y' type='slide' axis='0 1 0'/>\n"
    << "      <joint name='z' type='slide' axis='0 0 1'/>\n"
    << "      <joint name='psi' type='hinge' axis='0 0 1'/>\n"
    << "      <joint name='theta' type='hinge' axis='0 1 0'/>\n"
    << "      <joint name='phi' type='hinge' axis='1 0 0'/>\n"
    << "      <inertial pos='0 0 0' mass='" << p.base_mass << "' diaginertia='"
    << vec(p.base_inertia) << "'/>\n"
    << "      <body name='link1' pos='" << vec(p.mount_offset) << "'>\n"
    << "        <joint name='q1' type='hinge' axis='" << vec(p.joint_axes[0]) << "'/>\n"
    << "        <inertial pos='0 0 " << -l1.com_fraction * l1.length << "' mass='" << l1.mass
    << "' diaginertia='" << vec(l1.inertia) << "'/>\n"
    << "        <body name='link2' pos='0 0 " << -l1.length << "'>\n"
    << "          <joint name='q2' type='hinge' axis='" << vec(p.joint_axes[1]) << "'/>\n"
    << "          <inertial pos='0 0 " << -l2.com_fraction * l2.length << "' mass='" << l2.mass
    << "' diaginertia='" << vec(l2.inertia) << "'/>\n"
    << "        </body>\n"
    << "      </body>\n"
    << "    </body>\n"
    << "  </worldbody>\n"
    << "</mujoco>\n";
  return s.str();
}

namespace {

// MuJoCo 2.2.2 loads models from files only: through a temporary one.
mjModel* loadModel(const std::string& text) {
  char path[] = "/tmp/amsim-mujoco-XXXXXX.xml";
  const int fd = mkstemps(path, 4);
  if (fd < 0) throw std::runtime_error("cannot create a temporary MuJoCo model file");
  close(fd);
  {
    std::ofstream out(path);
    out << text;
  }
  char error[1000] = "";
  mjModel* model = mj_loadXML(path, nullptr, error, sizeof error);
  std::remove(path);
  if (!model) throw std::runtime_error(std::string("MuJoCo rejected the model: ") + error);
  return model;
}

}  // namespace

MujocoOracle::MujocoOracle(const sim::ModelParams& params) {
  model_ = loadModel(xml(params));
  data_ = mj_makeData(model_);
}

MujocoOracle::~MujocoOracle() {
  if (data_) mj_deleteData(data_);
  if (model_) mj_deleteModel(model_);
}

void MujocoOracle::evaluate(const Vec8& xi, const Vec8& xi_dot, Mat8& M, Vec8& C_xidot,
                            Vec8& G) {
  for (int i = 0; i < kDof; ++i) {
    data_->qpos[kToMujoco[i]] = xi[i];
    data_->qvel[kToMujoco[i]] = 0.0;
  }
  mj_forward(model_, data_);
  Vec8 gravity_mj;
  for (int i = 0; i < kDof; ++i) gravity_mj[i] = data_->qfrc_bias[i];
  mjtNum dense[kDof * kDof];
  mj_fullM(model_, dense, data_->qM);

  for (int i = 0; i < kDof; ++i) data_->qvel[kToMujoco[i]] = xi_dot[i];
  mj_forward(model_, data_);
  for (int i = 0; i < kDof; ++i) {
    G[i] = gravity_mj[kToMujoco[i]];
    C_xidot[i] = data_->qfrc_bias[kToMujoco[i]] - gravity_mj[kToMujoco[i]];
    for (int j = 0; j < kDof; ++j) M(i, j) = dense[kToMujoco[i] * kDof + kToMujoco[j]];
  }
}

// ------------------------------------------------------------------------- trees

namespace {

constexpr const char* kBaseJoints[6] = {"base_x", "base_y", "base_z", "base_phi", "base_theta", "base_psi"};

std::string armJointName(int body) { return std::string("j").append(std::to_string(body)); }

void writeBody(std::ostringstream& s, const sim::RigidBodyTree& t, const std::vector<std::vector<int>>& children,
               int i, int depth) {
  const sim::TreeBody& b = t.bodies[i];
  const std::string pad(2 * depth, ' ');
  s << pad << "<body name='b" << i << "'";
  if (i > 0) {
    const Eigen::Quaterniond q(b.origin_rotation);
    s << " pos='" << vec(b.origin_translation) << "' quat='" << q.w() << ' ' << q.x() << ' ' << q.y() << ' '
      << q.z() << "'";
  }
  s << ">\n";
  if (i == 0) {
    s << pad << "  <joint name='base_x' type='slide' axis='1 0 0'/>\n"
      << pad << "  <joint name='base_y' type='slide' axis='0 1 0'/>\n"
      << pad << "  <joint name='base_z' type='slide' axis='0 0 1'/>\n"
      << pad << "  <joint name='base_psi' type='hinge' axis='0 0 1'/>\n"
      << pad << "  <joint name='base_theta' type='hinge' axis='0 1 0'/>\n"
      << pad << "  <joint name='base_phi' type='hinge' axis='1 0 0'/>\n";
  } else {
    s << pad << "  <joint name='" << armJointName(i) << "' type='"
      << (b.joint == sim::JointType::kPrismatic ? "slide" : "hinge") << "' axis='" << vec(b.axis) << "'/>\n";
  }
  // Principal axes computed here in double precision: MuJoCo's own diagonalization of a
  // fullinertia (mju_eig3, iterative) stops near 1e-10 relative.
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(b.inertia);
  Mat3 axes = eig.eigenvectors();
  if (axes.determinant() < 0.0) axes.col(2) = -axes.col(2);
  const Eigen::Quaterniond qi(axes);
  s << pad << "  <inertial pos='" << vec(b.com) << "' quat='" << qi.w() << ' ' << qi.x() << ' ' << qi.y() << ' '
    << qi.z() << "' mass='" << b.mass << "' diaginertia='" << vec(eig.eigenvalues()) << "'/>\n";
  for (int c : children[i]) writeBody(s, t, children, c, depth + 1);
  s << pad << "</body>\n";
}

}  // namespace

std::string TreeMujocoOracle::xml(const sim::RigidBodyTree& t) {
  std::vector<std::vector<int>> children(t.bodies.size());
  for (std::size_t i = 1; i < t.bodies.size(); ++i) children[t.bodies[i].parent].push_back(static_cast<int>(i));
  std::ostringstream s;
  s.precision(17);
  s << "<mujoco model='tree'>\n"
    << "  <option gravity='0 0 " << -t.gravity << "' timestep='0.001'/>\n"
    << "  <worldbody>\n";
  writeBody(s, t, children, 0, 2);
  s << "  </worldbody>\n"
    << "</mujoco>\n";
  return s.str();
}

TreeMujocoOracle::TreeMujocoOracle(const sim::RigidBodyTree& tree) {
  const sim::RigidBodyTree merged = sim::mergeFixedJoints(tree);
  coordinates_ = 6 + static_cast<int>(merged.bodies.size()) - 1;
  model_ = loadModel(xml(merged));
  data_ = mj_makeData(model_);
  if (model_->nv != coordinates_ || model_->nq != coordinates_)
    throw std::runtime_error("MuJoCo's model has " + std::to_string(model_->nv) + " dofs, expected " +
                             std::to_string(coordinates_));
  for (int c = 0; c < coordinates_; ++c) {
    const std::string name = c < 6 ? kBaseJoints[c] : armJointName(c - 5);
    const int id = mj_name2id(model_, mjOBJ_JOINT, name.c_str());
    if (id < 0 || model_->jnt_dofadr[id] != model_->jnt_qposadr[id])
      throw std::runtime_error("MuJoCo's model lacks joint " + name);
    dof_[c] = model_->jnt_dofadr[id];
  }
}

TreeMujocoOracle::~TreeMujocoOracle() {
  if (data_) mj_deleteData(data_);
  if (model_) mj_deleteModel(model_);
}

void TreeMujocoOracle::setState(const VecN& xi, const VecN& xi_dot) {
  for (int c = 0; c < coordinates_; ++c) {
    data_->qpos[dof_[c]] = xi[c];
    data_->qvel[dof_[c]] = xi_dot[c];
  }
}

void TreeMujocoOracle::evaluate(const VecN& xi, const VecN& xi_dot, MatN& M, VecN& C_xidot,
                                VecN& G) {
  const int N = coordinates_;
  setState(xi, VecN::Zero(N));
  mj_forward(model_, data_);
  std::vector<mjtNum> gravity(data_->qfrc_bias, data_->qfrc_bias + N);
  std::vector<mjtNum> dense(static_cast<std::size_t>(N) * N);
  mj_fullM(model_, dense.data(), data_->qM);
  setState(xi, xi_dot);
  mj_forward(model_, data_);
  M.resize(N, N);
  C_xidot.resize(N);
  G.resize(N);
  for (int i = 0; i < N; ++i) {
    G[i] = gravity[dof_[i]];
    C_xidot[i] = data_->qfrc_bias[dof_[i]] - gravity[dof_[i]];
    for (int j = 0; j < N; ++j) M(i, j) = dense[dof_[i] * N + dof_[j]];
  }
}

}  // namespace amsim::test
