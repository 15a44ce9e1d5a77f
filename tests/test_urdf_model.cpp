// URDF files as the rigid-body tree: the shipped models, the mapping rules, and one test
// per rejected input (each error names the file, the element and the problem).
#include "server/io/urdf_model.hpp"
#include "sim/model.hpp"
#include "sim/tree_model.hpp"
#include "support/random.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace amsim::io {
namespace {

using sim::JointType;
using sim::RigidBodyTree;

std::string modelPath(const std::string& name) { return std::string(AMSIM_MODELS_DIR) + "/" + name; }

const char* kInertial =
    "<inertial><mass value='0.1'/><inertia ixx='1e-4' ixy='0' ixz='0' iyy='1e-4' iyz='0' izz='1e-4'/></inertial>";

std::string link(const std::string& name, const std::string& inertial = kInertial) {
  return "<link name='" + name + "'>" + inertial + "</link>\n";
}

std::string joint(const std::string& name, const std::string& type, const std::string& parent,
                  const std::string& child, const std::string& extra = "<axis xyz='0 1 0'/>") {
  // urdfdom requires <limit> on revolute and prismatic joints.
  const std::string limit =
      type == "revolute" || type == "prismatic" ? "<limit lower='-1' upper='1' effort='1' velocity='1'/>" : "";
  return "<joint name='" + name + "' type='" + type + "'><parent link='" + parent + "'/><child link='" + child +
         "'/><origin xyz='0 0 -0.1'/>" + extra + limit + "</joint>\n";
}

std::string robot(const std::string& body) {
  return "<?xml version='1.0'?>\n<robot name='test'>\n" + link("base", "<inertial><mass value='2'/><inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' izz='2'/></inertial>") +
         body + "</robot>\n";
}

// Expects treeFromUrdf to reject `text` with a message that contains every one of `parts`,
// and prints nothing (urdfdom's console output is captured).
void expectRejected(const std::string& text, std::initializer_list<std::string> parts) {
  testing::internal::CaptureStderr();
  try {
    treeFromUrdf(text, "bad.urdf");
    testing::internal::GetCapturedStderr();
    ADD_FAILURE() << "accepted:\n" << text;
  } catch (const Error& e) {
    const std::string printed = testing::internal::GetCapturedStderr();
    EXPECT_EQ(printed, "") << "urdfdom printed to stderr";
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
    EXPECT_EQ(e.code(), "invalid_urdf");
    const std::string message = e.what();
    EXPECT_EQ(message.rfind("bad.urdf: ", 0), 0u) << message;
    for (const std::string& p : parts) EXPECT_NE(message.find(p), std::string::npos) << "'" << p << "' not in: " << message;
  }
}

void expectSameTree(const RigidBodyTree& a, const RigidBodyTree& b) {
  EXPECT_EQ(a.gravity, b.gravity);
  ASSERT_EQ(a.bodies.size(), b.bodies.size());
  for (std::size_t i = 0; i < a.bodies.size(); ++i) {
    SCOPED_TRACE("body " + std::to_string(i));
    const sim::TreeBody &x = a.bodies[i], &y = b.bodies[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.joint_name, y.joint_name);
    EXPECT_EQ(x.parent, y.parent);
    EXPECT_EQ(x.joint, y.joint);
    EXPECT_EQ(x.mass, y.mass);
    EXPECT_EQ(x.com, y.com);
    EXPECT_EQ(x.inertia, y.inertia);
    if (i > 0) {
      EXPECT_EQ(x.axis, y.axis);
      EXPECT_EQ(x.origin_translation, y.origin_translation);
      EXPECT_EQ(x.origin_rotation, y.origin_rotation);
    }
  }
}

// models/paper.urdf is exactly the paper preset's vehicle: the same tree, bit for bit, as
// the closed-form model's parameters, and so the same dynamics.
TEST(UrdfModel, PaperUrdfIsExactlyThePaperPreset) {
  const RigidBodyTree urdf = sim::mergeFixedJoints(loadUrdfFile(modelPath("paper.urdf")));
  const RigidBodyTree params = sim::mergeFixedJoints(sim::treeFromParams(sim::ModelParams{}));
  expectSameTree(urdf, params);
  const sim::TreeModel a(urdf), b(params);
  const sim::Model closed;
  test::Random rnd(201);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec8 xi = rnd.positions(), xi_dot = rnd.velocities();
    sim::TreeDynamics da, db;
    a.evaluate(VecN(xi), VecN(xi_dot), da);
    b.evaluate(VecN(xi), VecN(xi_dot), db);
    EXPECT_EQ(da.M, db.M);
    EXPECT_EQ(da.C_xidot, db.C_xidot);
    EXPECT_EQ(da.G, db.G);
    sim::Dynamics d;
    closed.evaluate(xi, xi_dot, d);
    EXPECT_LT((da.M - d.M).norm(), 1e-12 * d.M.norm());
  }
}

TEST(UrdfModel, LoadsTheShippedModels) {
  struct Expected {
    const char* file;
    std::vector<std::string> joints;
  };
  const std::vector<Expected> models = {
      {"paper.urdf", {"q1", "q2"}},
      {"arm3_pyp.urdf", {"shoulder_pitch", "wrist_yaw", "wrist_pitch"}},
      {"dual_arm.urdf", {"left_shoulder", "left_elbow", "right_shoulder", "right_elbow"}},
      {"arm7.urdf", {"joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "joint7"}},
  };
  for (const Expected& m : models) {
    SCOPED_TRACE(m.file);
    const sim::TreeModel model(loadUrdfFile(modelPath(m.file)));
    std::vector<std::string> names = model.coordinateNames();
    names.erase(names.begin(), names.begin() + 6);
    EXPECT_EQ(names, m.joints);
  }
  const sim::TreeModel dual7(loadUrdfFile(modelPath("dual_arm7.urdf")));
  EXPECT_EQ(dual7.coordinates(), sim::kMaxCoordinates);
  EXPECT_EQ(dual7.coordinateNames()[6], "left_joint1");
  EXPECT_EQ(dual7.coordinateNames()[13], "right_joint1");
}

// arm3_pyp: the gripper's fixed joint merges it into the forearm; the forearm's inertial rpy
// (a quarter turn about y) turns its rod inertia diag(6e-5, 6e-5, 3e-6) into
// diag(3e-6, 6e-5, 6e-5) in the link frame; axes and origins as written.
TEST(UrdfModel, MapsInertialRotationsFixedJointsAxesAndOrigins) {
  const RigidBodyTree raw = loadUrdfFile(modelPath("arm3_pyp.urdf"));
  ASSERT_EQ(raw.bodies.size(), 5u);
  EXPECT_EQ(raw.bodies[4].name, "gripper");
  EXPECT_EQ(raw.bodies[4].joint, JointType::kFixed);
  const sim::TreeBody& forearm = raw.bodies[3];
  EXPECT_LT((forearm.inertia - Vec3(3e-6, 6e-5, 6e-5).asDiagonal().toDenseMatrix()).norm(), 1e-19);
  EXPECT_EQ(forearm.com, Vec3(0.05, 0, 0));
  EXPECT_EQ(raw.bodies[2].axis, Vec3(0, 0, 1));
  EXPECT_EQ(raw.bodies[1].origin_translation, Vec3(0.02, 0, -0.06));
  const RigidBodyTree merged = sim::mergeFixedJoints(raw);
  ASSERT_EQ(merged.bodies.size(), 4u);
  EXPECT_NEAR(merged.bodies[3].mass, 0.075, 1e-15);
  EXPECT_NEAR(merged.bodies[3].com.x(), (0.045 * 0.05 + 0.03 * 0.12) / 0.075, 1e-15);
  ASSERT_EQ(merged.bodies[3].fixed_frames.size(), 1u);
  EXPECT_EQ(merged.bodies[3].fixed_frames[0].name, "gripper");
}

TEST(UrdfModel, JointOriginRpyAndUnnormalizedAxes) {
  const std::string text = robot(joint("j1", "continuous", "base", "l1",
                                       "<axis xyz='0 0 2'/></joint><joint name='unused' type='fixed'><parent "
                                       "link='l1'/><child link='l2'/><origin xyz='0 0 0' rpy='0 0 1.5707963267948966'/>") +
                                 link("l1") + link("l2", ""));
  const RigidBodyTree t = treeFromUrdf(text, "t.urdf");
  EXPECT_EQ(t.bodies[1].axis, Vec3(0, 0, 1));
  EXPECT_EQ(t.bodies[1].joint, JointType::kRevolute);
  const Mat3 Rz = Eigen::AngleAxisd(M_PI / 2, Vec3::UnitZ()).toRotationMatrix();
  EXPECT_LT((t.bodies[2].origin_rotation - Rz).norm(), 1e-15);
}

// Coordinates follow the tree depth first, siblings in the order their joints appear in the
// file (not urdfdom's alphabetical one), and a prismatic joint is a sliding coordinate.
TEST(UrdfModel, OrdersCoordinatesDepthFirstInFileOrder) {
  const std::string text = robot(joint("zeta", "revolute", "base", "z1") + link("z1") +
                                 joint("alpha", "revolute", "base", "a1") + link("a1") +
                                 joint("zeta_child", "prismatic", "z1", "z2") + link("z2") +
                                 joint("alpha_child", "revolute", "a1", "a2") + link("a2"));
  const sim::TreeModel model(treeFromUrdf(text, "order.urdf"));
  const std::vector<std::string> expected = {"x", "y", "z", "phi", "theta", "psi",
                                             "zeta", "zeta_child", "alpha", "alpha_child"};
  EXPECT_EQ(model.coordinateNames(), expected);
  EXPECT_EQ(model.tree().bodies[2].joint, JointType::kPrismatic);
}

TEST(UrdfModel, RejectsAMalformedFile) { expectRejected("<robot name='x'><link name='a'>", {"not well-formed XML"}); }

TEST(UrdfModel, RejectsADocumentThatIsNotARobot) { expectRejected("<model/>", {"not <robot>"}); }

TEST(UrdfModel, RejectsAJointWhoseParentIsNotALink) {
  expectRejected(robot(joint("j1", "revolute", "nowhere", "l1") + link("l1")),
                 {"<joint name='j1'>", "parent 'nowhere' is not a link"});
}

TEST(UrdfModel, RejectsAJointWhoseChildLinkIsMissing) {
  expectRejected(robot(joint("j1", "revolute", "base", "l1")), {"<joint name='j1'>", "child 'l1' is not a link"});
}

TEST(UrdfModel, RejectsAJointWithoutParent) {
  expectRejected(robot("<joint name='j1' type='revolute'><child link='l1'/></joint>" + link("l1")),
                 {"<joint name='j1'>", "no <parent"});
}

TEST(UrdfModel, RejectsZeroMassOnAMovingBody) {
  expectRejected(robot(joint("j1", "revolute", "base", "l1") +
                       link("l1", "<inertial><mass value='0'/><inertia ixx='1e-4' ixy='0' ixz='0' iyy='1e-4' "
                                  "iyz='0' izz='1e-4'/></inertial>")),
                 {"<link name='l1'>", "moved by joint 'j1'", "zero mass"});
}

TEST(UrdfModel, RejectsNegativeMass) {
  expectRejected(robot(joint("j1", "revolute", "base", "l1") +
                       link("l1", "<inertial><mass value='-0.1'/><inertia ixx='1e-4' ixy='0' ixz='0' iyy='1e-4' "
                                  "iyz='0' izz='1e-4'/></inertial>")),
                 {"<link name='l1'>", "<mass value='-0.1", "negative"});
}

TEST(UrdfModel, RejectsAMovingBodyWithoutInertial) {
  expectRejected(robot(joint("j1", "revolute", "base", "l1") + link("l1", "")),
                 {"<link name='l1'>", "moved by joint 'j1'", "no <inertial>"});
}

TEST(UrdfModel, RejectsARootWithoutInertial) {
  expectRejected("<robot name='r'><link name='base'/>" + joint("j1", "revolute", "base", "l1") + link("l1") +
                     "</robot>",
                 {"<link name='base'>", "root link", "no <inertial>"});
}

TEST(UrdfModel, AcceptsAMasslessLinkOnAFixedJoint) {
  const RigidBodyTree t =
      treeFromUrdf(robot(joint("j1", "revolute", "base", "l1") + link("l1") + joint("cam", "fixed", "l1", "camera") +
                         link("camera", "")),
                   "ok.urdf");
  EXPECT_EQ(sim::TreeModel(t).armCoordinates(), 1);
}

TEST(UrdfModel, RejectsMimicJoints) {
  expectRejected(robot(joint("j1", "revolute", "base", "l1") + link("l1") +
                       joint("j2", "revolute", "l1", "l2", "<axis xyz='0 1 0'/><mimic joint='j1' multiplier='1'/>") +
                       link("l2")),
                 {"<joint name='j2'>", "<mimic> is not supported"});
}

TEST(UrdfModel, RejectsPlanarJoints) {
  expectRejected(robot(joint("j1", "planar", "base", "l1") + link("l1")),
                 {"<joint name='j1'>", "type 'planar' is not supported"});
}

TEST(UrdfModel, RejectsFloatingJoints) {
  expectRejected(robot(joint("j1", "floating", "base", "l1") + link("l1")),
                 {"<joint name='j1'>", "type 'floating' is not supported"});
}

TEST(UrdfModel, RejectsUnknownJointTypes) {
  expectRejected(robot(joint("j1", "hinge", "base", "l1") + link("l1")), {"<joint name='j1'>", "unknown joint type 'hinge'"});
}

TEST(UrdfModel, RejectsAZeroAxis) {
  expectRejected(robot(joint("j1", "revolute", "base", "l1", "<axis xyz='0 0 0'/>") + link("l1")),
                 {"<joint name='j1'>", "<axis xyz> must be a non-zero vector"});
}

TEST(UrdfModel, RejectsMoreCoordinatesThanSupported) {
  std::string body;
  std::string parent = "base";
  for (int i = 1; i <= sim::kMaxArmJoints + 1; ++i) {
    const std::string index = std::to_string(i);
    const std::string l = std::string("l").append(index);
    body += joint(std::string("j").append(index), "revolute", parent, l) + link(l);
    parent = l;
  }
  expectRejected(robot(body), {"15 moving joints", "at most 14"});
}

// urdfdom accepts some malformed values with an error line and a zeroed inertial; that line
// becomes the error.
TEST(UrdfModel, RejectsAMalformedValue) {
  expectRejected(robot(joint("j1", "revolute", "base", "l1") +
                       link("l1", "<inertial><mass value='abc'/><inertia ixx='1e-4' ixy='0' ixz='0' iyy='1e-4' "
                                  "iyz='0' izz='1e-4'/></inertial>")),
                 {"malformed element"});
}

TEST(UrdfModel, RejectsTwoRoots) {
  expectRejected(robot(link("stray")), {"urdfdom rejected the model", "root"});
}

TEST(UrdfModel, RejectsAnUnreadableFile) {
  try {
    loadUrdfFile("/nonexistent/model.urdf");
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/model.urdf: cannot read"), std::string::npos);
  }
}

TEST(UrdfModel, ReportsAnInvalidInertiaWithTheFileAndTheBody) {
  expectRejected(robot(joint("j1", "revolute", "base", "l1") +
                       link("l1", "<inertial><mass value='0.1'/><inertia ixx='-1e-4' ixy='0' ixz='0' iyy='1e-4' "
                                  "iyz='0' izz='1e-4'/></inertial>")),
                 {"'l1'", "positive semi-definite"});
}

}  // namespace
}  // namespace amsim::io
