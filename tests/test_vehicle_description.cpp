// The vehicle description clients draw from: its coordinates and bodies for the shipped
// models, and world poses computed from the JSON alone (as the dashboard does) against the
// tree model's at random states; shapes of merged links land where the link is.
#include "server/io/vehicle_description.hpp"
#include "sim/core/error.hpp"
#include "sim/tree_model.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace amsim::io {
namespace {

using nlohmann::json;

std::string modelPath(const std::string& name) { return std::string(AMSIM_MODELS_DIR) + "/" + name; }

std::string fileText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

json describe(const std::string& model) { return urdfVehicleDescription(fileText(modelPath(model)), model); }

Vec3 vec3(const json& j) { return Vec3(j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()); }

Mat3 mat3(const json& j) {
  Mat3 m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = j.at(3 * r + c).get<double>();
  return m;
}

struct Pose {
  Vec3 p;
  Mat3 R;
};

Mat3 baseRotation(const VecN& xi) {
  return (Eigen::AngleAxisd(xi[5], Vec3::UnitZ()) * Eigen::AngleAxisd(xi[4], Vec3::UnitY()) *
          Eigen::AngleAxisd(xi[3], Vec3::UnitX()))
      .toRotationMatrix();
}

// Moves a joint frame (p, R) by its joint: about the axis, or along it.
Pose jointMotion(const Pose& joint_frame, bool prismatic, const Vec3& axis, double q) {
  if (prismatic) return {joint_frame.p + joint_frame.R * axis * q, joint_frame.R};
  return {joint_frame.p, joint_frame.R * Eigen::AngleAxisd(q, axis).toRotationMatrix()};
}

// Forward kinematics from the description alone: what a client does.
std::vector<Pose> posesFromDescription(const json& d, const VecN& xi) {
  std::vector<Pose> out;
  for (const json& b : d.at("bodies")) {
    const int parent = b.at("parent").get<int>();
    if (parent < 0) {
      out.push_back({Vec3(xi[0], xi[1], xi[2]), baseRotation(xi)});
      continue;
    }
    const Pose& up = out.at(parent);
    const Pose frame{up.p + up.R * vec3(b["origin"]["translation"]), up.R * mat3(b["origin"]["rotation"])};
    out.push_back(jointMotion(frame, b.at("joint") == "prismatic", vec3(b.at("axis")), xi[b.at("coordinate").get<int>()]));
  }
  return out;
}

// Every link's pose from the tree as loaded (fixed joints not merged): an independent
// path to where a merged link and its shapes must be.
std::map<std::string, Pose> linkPoses(const sim::RigidBodyTree& raw, const VecN& xi) {
  std::vector<Pose> poses;
  std::map<std::string, Pose> out;
  int coordinate = 6;
  for (const sim::TreeBody& b : raw.bodies) {
    if (b.parent < 0) {
      poses.push_back({Vec3(xi[0], xi[1], xi[2]), baseRotation(xi)});
    } else {
      const Pose& up = poses.at(b.parent);
      const Pose frame{up.p + up.R * b.origin_translation, up.R * b.origin_rotation};
      poses.push_back(b.joint == sim::JointType::kFixed
                          ? frame
                          : jointMotion(frame, b.joint == sim::JointType::kPrismatic, b.axis.normalized(), xi[coordinate++]));
    }
    out[b.name] = poses.back();
  }
  return out;
}

VecN randomState(std::mt19937& gen, int coordinates) {
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  VecN xi(coordinates);
  for (int i = 0; i < coordinates; ++i) xi[i] = u(gen);
  return xi;
}

std::vector<std::string> names(const json& list) {
  std::vector<std::string> out;
  for (const json& e : list) out.push_back(e.at("name").get<std::string>());
  return out;
}

// Poses from the description equal the tree model's (whose bodies are the merged tree's),
// and every shape's world pose from the description equals its link's pose (from the tree
// as loaded) composed with the shape's pose from the file.
void expectPosesMatchTheModel(const std::string& text, const std::string& model) {
  SCOPED_TRACE(model);
  const sim::RigidBodyTree raw = treeFromUrdf(text, model);
  const UrdfShapes shapes = shapesFromUrdf(text, model);
  const json d = vehicleDescription(raw, shapes);
  const sim::TreeModel tree(raw);
  ASSERT_EQ(d["bodies"].size(), tree.tree().bodies.size());
  ASSERT_EQ(d["shapes"].size(), shapes.shapes.size());
  std::mt19937 gen(401);
  for (int trial = 0; trial < 25; ++trial) {
    const VecN xi = randomState(gen, tree.coordinates());
    sim::TreePoses expected;
    tree.poses(xi, expected);
    const std::vector<Pose> got = posesFromDescription(d, xi);
    for (int k = 0; k < expected.bodies; ++k) {
      EXPECT_LT((got[k].p - expected.position[k]).norm(), 1e-12) << "body " << k;
      EXPECT_LT((got[k].R - expected.rotation[k]).norm(), 1e-12) << "body " << k;
    }
    const std::map<std::string, Pose> links = linkPoses(raw, xi);
    for (std::size_t i = 0; i < shapes.shapes.size(); ++i) {
      const VehicleShape& s = shapes.shapes[i];
      const json& js = d["shapes"][i];
      const Pose& body = got.at(js["body"].get<int>());
      const Pose& link = links.at(s.link);
      EXPECT_LT(((body.p + body.R * vec3(js["translation"])) - (link.p + link.R * s.translation)).norm(), 1e-12) << s.link;
      EXPECT_LT((body.R * mat3(js["rotation"]) - link.R * s.rotation).norm(), 1e-12) << s.link;
    }
    for (const json& f : d["frames"]) {
      const Pose& body = got.at(f["body"].get<int>());
      const Pose& link = links.at(f["name"].get<std::string>());
      EXPECT_LT(((body.p + body.R * vec3(f["translation"])) - link.p).norm(), 1e-12);
      EXPECT_LT((body.R * mat3(f["rotation"]) - link.R).norm(), 1e-12);
    }
  }
}

TEST(VehicleDescription, PosesFromTheDescriptionAreTheTreeModels) {
  for (const char* model : {"paper.urdf", "arm3_pyp.urdf", "dual_arm.urdf", "arm7.urdf", "dual_arm7.urdf"})
    expectPosesMatchTheModel(fileText(modelPath(model)), model);
}

// Fixed joints with rotated origins, one on another (a camera on a bracket on the wrist),
// each merged link drawn by a shape that is itself turned: the shapes' poses compose.
TEST(VehicleDescription, ShapesOfRotatedMergedLinksComposeTheirPoses) {
  const std::string inertial =
      "<inertial><mass value='0.1'/><inertia ixx='1e-4' ixy='0' ixz='0' iyy='1e-4' iyz='0' izz='1e-4'/></inertial>";
  const std::string box = "<visual><origin xyz='0.01 0.02 0.03' rpy='0.3 0.2 0.1'/><geometry><box size='0.1 0.05 0.02'/></geometry></visual>";
  const std::string text =
      "<robot name='r'><link name='base'><inertial><mass value='2'/><inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' "
      "izz='2'/></inertial>" + box + "</link>"
      "<joint name='shoulder' type='revolute'><parent link='base'/><child link='arm'/><origin xyz='0.1 0 -0.05' rpy='0 0.4 0'/>"
      "<axis xyz='0 1 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint>"
      "<link name='arm'>" + inertial + box + "</link>"
      "<joint name='bracket_mount' type='fixed'><parent link='arm'/><child link='bracket'/><origin xyz='0.2 0 0' rpy='0.5 -0.3 1.1'/></joint>"
      "<link name='bracket'>" + box + "</link>"
      "<joint name='camera_mount' type='fixed'><parent link='bracket'/><child link='camera'/><origin xyz='0 0.03 0.01' rpy='-0.7 0.2 0.4'/></joint>"
      "<link name='camera'>" + inertial + box + "</link>"
      "<joint name='slide' type='prismatic'><parent link='camera'/><child link='lens'/><origin xyz='0.02 0 0' rpy='0.1 0.1 0.1'/>"
      "<axis xyz='1 0 0'/><limit lower='0' upper='0.1' effort='1' velocity='1'/></joint>"
      "<link name='lens'>" + inertial + box + "</link></robot>";
  const json d = urdfVehicleDescription(text, "rotated.urdf");
  EXPECT_EQ(names(d["bodies"]), (std::vector<std::string>{"base", "arm", "lens"}));
  EXPECT_EQ(names(d["frames"]), (std::vector<std::string>{"bracket", "camera"}));
  expectPosesMatchTheModel(text, "rotated.urdf");
}

TEST(VehicleDescription, PaperUrdf) {
  const json d = describe("paper.urdf");
  EXPECT_EQ(names(d["coordinates"]), (std::vector<std::string>{"x", "y", "z", "phi", "theta", "psi", "q1", "q2"}));
  std::vector<std::string> units;
  for (const json& c : d["coordinates"]) units.push_back(c["unit"]);
  EXPECT_EQ(units, (std::vector<std::string>{"m", "m", "m", "rad", "rad", "rad", "rad", "rad"}));
  ASSERT_EQ(d["bodies"].size(), 3u);
  EXPECT_EQ(d["bodies"][0]["joint"], "free");
  EXPECT_EQ(d["bodies"][0]["parent"], -1);
  EXPECT_EQ(d["bodies"][0]["coordinate"], -1);
  EXPECT_EQ(d["bodies"][2]["parent"], 1);
  EXPECT_EQ(d["bodies"][2]["coordinate"], 7);
  EXPECT_EQ(d["bodies"][2]["joint"], "revolute");
  EXPECT_EQ(vec3(d["bodies"][2]["origin"]["translation"]), Vec3(0, 0, -0.015));
  EXPECT_EQ(d["shapes"][0]["kind"], "box");
  EXPECT_EQ(d["shapes"][1]["kind"], "cylinder");
  EXPECT_TRUE(d["frames"].empty());
  EXPECT_TRUE(d["skipped"].empty());
}

// The gripper's fixed joint merges it into the forearm: four bodies, the gripper a frame of
// body 3, its box at the gripper's place in the forearm's frame.
TEST(VehicleDescription, Arm3MergesTheGripper) {
  const json d = describe("arm3_pyp.urdf");
  EXPECT_EQ(names(d["coordinates"]), (std::vector<std::string>{"x", "y", "z", "phi", "theta", "psi", "shoulder_pitch",
                                                               "wrist_yaw", "wrist_pitch"}));
  EXPECT_EQ(names(d["bodies"]), (std::vector<std::string>{"base", "upper_arm", "wrist", "forearm"}));
  ASSERT_EQ(d["frames"].size(), 1u);
  EXPECT_EQ(d["frames"][0]["name"], "gripper");
  EXPECT_EQ(d["frames"][0]["body"], 3);
  EXPECT_EQ(vec3(d["frames"][0]["translation"]), Vec3(0.1, 0, 0));
  const json& gripper = d["shapes"][4];
  EXPECT_EQ(gripper["link"], "gripper");
  EXPECT_EQ(gripper["body"], 3);
  EXPECT_EQ(gripper["kind"], "box");
  EXPECT_LT((vec3(gripper["translation"]) - Vec3(0.12, 0, 0)).norm(), 1e-15);
}

TEST(VehicleDescription, DualArmIsATree) {
  const json d = describe("dual_arm.urdf");
  EXPECT_EQ(names(d["coordinates"]), (std::vector<std::string>{"x", "y", "z", "phi", "theta", "psi", "left_shoulder",
                                                               "left_elbow", "right_shoulder", "right_elbow"}));
  ASSERT_EQ(d["bodies"].size(), 5u);
  std::vector<int> parents, coordinates;
  for (const json& b : d["bodies"]) {
    parents.push_back(b["parent"]);
    coordinates.push_back(b["coordinate"]);
  }
  EXPECT_EQ(parents, (std::vector<int>{-1, 0, 1, 0, 3}));
  EXPECT_EQ(coordinates, (std::vector<int>{-1, 6, 7, 8, 9}));
  EXPECT_EQ(d["shapes"].size(), 5u);
}

TEST(VehicleDescription, APrismaticJointIsInMetres) {
  const std::string inertial =
      "<inertial><mass value='0.1'/><inertia ixx='1e-4' ixy='0' ixz='0' iyy='1e-4' iyz='0' izz='1e-4'/></inertial>";
  const std::string text =
      "<robot name='slide'><link name='base'><inertial><mass value='2'/><inertia ixx='1' ixy='0' ixz='0' iyy='1' "
      "iyz='0' izz='2'/></inertial></link><link name='rail'>" + inertial +
      "</link><joint name='extend' type='prismatic'><parent link='base'/><child link='rail'/><axis xyz='0 0 -2'/>"
      "<limit lower='0' upper='0.3' effort='5' velocity='1'/></joint></robot>";
  const json d = urdfVehicleDescription(text, "slide.urdf");
  EXPECT_EQ(d["coordinates"][6], (json{{"name", "extend"}, {"unit", "m"}}));
  EXPECT_EQ(d["bodies"][1]["joint"], "prismatic");
  EXPECT_EQ(vec3(d["bodies"][1]["axis"]), Vec3(0, 0, -1)) << "axes are normalized";
  EXPECT_TRUE(d["shapes"].empty());
}

TEST(VehicleDescription, ColoursAreSentOnlyWhenGiven) {
  UrdfShapes shapes;
  VehicleShape red;
  red.link = "link1";
  red.kind = VehicleShape::Kind::kSphere;
  red.radius = 0.01;
  red.rgba = {1.0, 0.0, 0.0, 0.5};
  red.has_color = true;
  VehicleShape plain = red;
  plain.has_color = false;
  shapes.shapes = {red, plain};
  const json d = vehicleDescription(sim::treeFromParams(sim::ModelParams{}), shapes);
  EXPECT_EQ(d["shapes"][0]["rgba"], json::array({1.0, 0.0, 0.0, 0.5}));
  EXPECT_EQ(d["shapes"][0]["radius"], 0.01);
  EXPECT_FALSE(d["shapes"][0].contains("length"));
  EXPECT_FALSE(d["shapes"][1].contains("rgba"));
}

TEST(VehicleDescription, AShapeOnAnUnknownLinkNamesIt) {
  UrdfShapes shapes;
  VehicleShape s;
  s.link = "nowhere";
  s.kind = VehicleShape::Kind::kSphere;
  s.radius = 1.0;
  shapes.shapes = {s};
  try {
    vehicleDescription(sim::treeFromParams(sim::ModelParams{}), shapes);
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.path(), "shapes.0.link");
    EXPECT_NE(std::string(e.what()).find("'nowhere'"), std::string::npos);
  }
}

// The closed-form vehicle's description is models/paper.urdf's (which is that vehicle), and
// it is the fixture the dashboard's kinematics tests read (web/test/fixtures).
TEST(VehicleDescription, TheParamsVehicleIsPaperUrdfAndTheWebFixture) {
  const json params = vehicleDescription(sim::ModelParams{});
  EXPECT_EQ(params, describe("paper.urdf"));
  const json fixture = json::parse(fileText(std::string(AMSIM_WEB_FIXTURES_DIR) + "/paper_vehicle.json"));
  EXPECT_EQ(params, fixture) << params.dump(2);
}

// Other parameters: the links' cylinders follow their lengths, the arm its axes and mount.
TEST(VehicleDescription, TheParamsVehicleFollowsItsParameters) {
  sim::ModelParams p;
  p.mount_offset = Vec3(0.01, 0.02, -0.03);
  p.joint_axes = {Vec3(1, 0, 0), Vec3(0, 3, 0)};
  p.links[0].length = 0.2;
  p.links[1].length = 0.3;
  const json d = vehicleDescription(p);
  EXPECT_EQ(vec3(d["bodies"][1]["origin"]["translation"]), Vec3(0.01, 0.02, -0.03));
  EXPECT_EQ(vec3(d["bodies"][2]["origin"]["translation"]), Vec3(0, 0, -0.2));
  EXPECT_EQ(vec3(d["bodies"][2]["axis"]), Vec3(0, 1, 0));
  EXPECT_EQ(d["shapes"][2]["length"], 0.3);
  EXPECT_EQ(d["shapes"][2]["radius"], 0.015);
  EXPECT_EQ(vec3(d["shapes"][2]["translation"]), Vec3(0, 0, -0.15));
  const sim::TreeModel tree(sim::treeFromParams(p));
  std::mt19937 gen(7);
  const VecN xi = randomState(gen, 8);
  sim::TreePoses expected;
  tree.poses(xi, expected);
  const std::vector<Pose> got = posesFromDescription(d, xi);
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT((got[k].p - expected.position[k]).norm(), 1e-12);
    EXPECT_LT((got[k].R - expected.rotation[k]).norm(), 1e-12);
  }
}

}  // namespace
}  // namespace amsim::io
