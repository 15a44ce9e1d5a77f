#include "support/mujoco_oracle.hpp"

#include <mujoco/mujoco.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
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

MujocoOracle::MujocoOracle(const sim::ModelParams& params) {
  char path[] = "/tmp/amsim-mujoco-XXXXXX.xml";
  const int fd = mkstemps(path, 4);
  if (fd < 0) throw std::runtime_error("cannot create a temporary MuJoCo model file");
  close(fd);
  {
    std::ofstream out(path);
    out << xml(params);
  }
  char error[1000] = "";
  model_ = mj_loadXML(path, nullptr, error, sizeof error);
  std::remove(path);
  if (!model_) throw std::runtime_error(std::string("MuJoCo rejected the model: ") + error);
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

}  // namespace amsim::test
