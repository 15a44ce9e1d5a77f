// The Foxglove payload builders: composing /tf's transforms gives back the model's pose
// (for a non-planar arm with a mount offset too), non-finite numbers are left out, and
// every schema is a JSON object typed as Lichtblick expects; a URDF vehicle's frames compose
// to the tree model's poses and its scene draws the file's shapes.
#include "server/io/foxglove_messages.hpp"

#include "server/io/scenario_json.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

namespace fg = amsim::io::foxglove;
using amsim::Mat3;
using amsim::Vec3;
using nlohmann::json;

namespace {

struct Pose {
  Vec3 p;
  Mat3 R;
};

Pose poseOf(const json& t) {
  const json& q = t["rotation"];
  const Eigen::Quaterniond quat(q["w"].get<double>(), q["x"].get<double>(), q["y"].get<double>(), q["z"].get<double>());
  return {Vec3(t["translation"]["x"], t["translation"]["y"], t["translation"]["z"]), quat.toRotationMatrix()};
}

Pose compose(const Pose& a, const Pose& b) { return {a.p + a.R * b.p, a.R * b.R}; }

void expectNear(const Vec3& a, const Vec3& b) { EXPECT_LT((a - b).norm(), 1e-12) << a.transpose() << " vs " << b.transpose(); }
void expectNear(const Mat3& a, const Mat3& b) { EXPECT_LT((a - b).norm(), 1e-12); }

void checkTransforms(const amsim::sim::ModelParams& params) {
  const amsim::sim::Model model(params);
  amsim::sim::Sample s;
  s.step = 1234;
  s.t = 1.234;
  s.xi << 0.3, -1.2, 6.1, 0.2, -0.15, 1.1, 0.7, -0.4;
  s.xi_ref << 0.25, -1.1, 6.0, 0.1, -0.05, 1.0, 0.5, 0.5;
  amsim::sim::Scenario scenario;
  scenario.model = params;
  const json tf = json::parse(fg::transformsPayload(fg::Vehicle(scenario), s, "abc"));
  ASSERT_EQ(tf["transforms"].size(), 4u);
  EXPECT_EQ(tf["transforms"][0]["timestamp"], (json{{"sec", 1}, {"nsec", 234000000}}));
  const Pose base = poseOf(tf["transforms"][0]);
  const Pose link1 = compose(base, poseOf(tf["transforms"][1]));
  const Pose link2 = compose(link1, poseOf(tf["transforms"][2]));
  const amsim::sim::VehiclePose expected = model.pose(s.xi);
  expectNear(base.p, expected.base);
  expectNear(base.R, expected.R_IB);
  expectNear(link1.p, expected.joint1);
  expectNear(link1.R, expected.R_link1);
  expectNear(link2.p, expected.joint2);
  expectNear(link2.R, expected.R_link2);
  // The links hang along their frames' -z, as the scene draws them.
  expectNear(link2.p + link2.R * Vec3(0, 0, -params.links[1].length), expected.tip);
  // The reference frame, in the world, at the sample's reference (the marker sits on it).
  EXPECT_EQ(tf["transforms"][3]["parent_frame_id"], "world");
  EXPECT_EQ(tf["transforms"][3]["child_frame_id"], "abc/reference");
  const Pose reference = poseOf(tf["transforms"][3]);
  expectNear(reference.p, Vec3(0.25, -1.1, 6.0));
  expectNear(reference.R, amsim::sim::rotationZYX(0.1, -0.05, 1.0));
}

void checkSchema(const json& s, const std::string& where) {
  ASSERT_TRUE(s.contains("type") && s["type"].is_string()) << where;
  const std::string type = s["type"];
  if (type == "object") {
    ASSERT_TRUE(s.contains("properties") && s["properties"].is_object()) << where;
    for (const auto& [k, v] : s["properties"].items()) checkSchema(v, where + "." + k);
  } else if (type == "array") {
    checkSchema(s["items"], where + "[]");
  } else {
    EXPECT_TRUE(type == "number" || type == "integer" || type == "string" || type == "boolean") << where;
  }
}

}  // namespace

TEST(FoxgloveMessages, TransformsComposeToTheModelsPose) { checkTransforms(amsim::sim::ModelParams{}); }

TEST(FoxgloveMessages, TransformsFollowJointAxesAndMountOffset) {
  amsim::sim::ModelParams p;
  p.mount_offset = Vec3(0.02, -0.01, -0.05);
  p.joint_axes = {Vec3(1, 0, 0), Vec3(0.0, 0.6, 0.8)};
  p.links[0].length = 0.3;
  p.links[1].length = 0.2;
  checkTransforms(p);
}

TEST(FoxgloveMessages, NonFiniteNumbersAreLeftOut) {
  amsim::sim::Sample s;
  s.t = 0.5;
  s.xi[2] = std::numeric_limits<double>::quiet_NaN();
  s.u[0] = std::numeric_limits<double>::infinity();
  const json state = json::parse(fg::statePayload(s));
  EXPECT_FALSE(state["xi"].contains("z"));
  EXPECT_TRUE(state["xi"].contains("x"));
  const json control = json::parse(fg::controlPayload(s));
  EXPECT_FALSE(control["u"].contains("x"));
  EXPECT_EQ(control["c_hat"].size(), 3u);
}

TEST(FoxgloveMessages, SchemasTypeEveryObject) {
  for (auto topic : {fg::Topic::kState, fg::Topic::kControl, fg::Topic::kEvents, fg::Topic::kScene,
                     fg::Topic::kReferencePath, fg::Topic::kTransforms}) {
    const json schema = json::parse(fg::schemaText(topic));
    EXPECT_EQ(schema["title"], fg::schemaName(topic));
    checkSchema(schema, fg::schemaName(topic));
  }
}

TEST(FoxgloveMessages, GainsBecomeTypedParameters) {
  const auto params = fg::gainParameters(amsim::control::defaultGains(amsim::control::ControllerType::kAnftsmc));
  ASSERT_FALSE(params.empty());
  for (const auto& p : params) EXPECT_EQ(p.values.size(), p.per_coordinate ? 8u : 1u) << p.name;
}

TEST(FoxgloveMessages, SimTimesReadAsDecimalSecondsToTheNanosecond) {
  EXPECT_EQ(fg::formatSimTime(190.02550000000002), "190.0255");
  EXPECT_EQ(fg::formatSimTime(0.213), "0.213");
  EXPECT_EQ(fg::formatSimTime(2.0), "2");
  EXPECT_EQ(fg::formatSimTime(0.0), "0");
  EXPECT_EQ(fg::formatSimTime(1e-9), "0.000000001");
  EXPECT_EQ(fg::formatSimTime(12345.6789), "12345.6789");
  EXPECT_EQ(fg::formatSimTime(std::nan("")), "?");
}

namespace {
std::vector<Vec3> pathPositions(const json& scenario) {
  const json path = json::parse(fg::referencePathPayload(amsim::io::scenarioFromJson(scenario), 0.0));
  std::vector<Vec3> out;
  for (const auto& p : path["poses"]) out.emplace_back(p["position"]["x"], p["position"]["y"], p["position"]["z"]);
  return out;
}
}  // namespace

TEST(FoxgloveMessages, ReferencePathIsSampledFinelyForAnyRunLength) {
  // The paper's circle (radius 1, period 4 s): 48 poses a period, whatever the run's length,
  // up to 12,000 poses.
  const double chord = 2 * std::sin(M_PI / fg::kPathPosesPerPeriod) + 1e-12;
  for (const double duration : {1.0, 600.0, 36000.0}) {
    const auto poses = pathPositions({{"preset", "paper"}, {"duration", duration}});
    EXPECT_GE(poses.size(), std::min<std::size_t>(12000, static_cast<std::size_t>(duration / 4 * 48))) << duration;
    EXPECT_LE(poses.size(), static_cast<std::size_t>(fg::kMaxPathPoses)) << duration;
    for (std::size_t i = 1; i < poses.size(); ++i)
      ASSERT_LE((poses[i] - poses[i - 1]).head<2>().norm(), chord) << duration << " s, pose " << i;
  }
  // A step: a pose just before the jump and one at it, so the path turns a corner there.
  const auto poses = pathPositions({{"preset", "paper"}, {"duration", 10.0},
                                    {"reference", {{"x", {{"type", "step"}, {"initial", 0.0}, {"final", 1.0}, {"time", 3.3}}},
                                                   {"y", 0.0}}}});
  std::size_t jumps = 0;
  for (std::size_t i = 1; i < poses.size(); ++i) {
    if (poses[i].x() == poses[i - 1].x()) continue;
    ++jumps;
    EXPECT_EQ(poses[i - 1].x(), 0.0);
    EXPECT_EQ(poses[i].x(), 1.0);
  }
  EXPECT_EQ(jumps, 1u);
}

namespace {

std::string readModel(const std::string& file) {
  std::ifstream in(std::string(AMSIM_MODELS_DIR) + "/" + file);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

amsim::sim::Scenario urdfScenario(const std::string& file) {
  return amsim::io::scenarioFromJson({{"model", {{"urdf_text", readModel(file)}}}});
}

// A pose per child frame, composed from world down the transforms (parents come first).
std::map<std::string, Pose> worldPoses(const json& tf) {
  std::map<std::string, Pose> out;
  out["world"] = {Vec3::Zero(), Mat3::Identity()};
  for (const auto& t : tf["transforms"]) {
    const std::string parent = t["parent_frame_id"];
    EXPECT_TRUE(out.count(parent)) << parent << " before " << t["child_frame_id"];
    out[t["child_frame_id"]] = compose(out[parent], poseOf(t));
  }
  return out;
}

}  // namespace

// A URDF vehicle's /tf has a frame per link: every merged body at sim::TreeModel::poses,
// a merged (fixed) link at its body's pose moved by its fixed offset, and the root link's
// own name at base_link; state and control are keyed by its joint names.
TEST(FoxgloveMessages, AUrdfVehiclesFramesComposeToTheTreeModelsPoses) {
  const amsim::sim::Scenario scenario = urdfScenario("arm3_pyp.urdf");
  const fg::Vehicle vehicle(scenario);
  ASSERT_EQ(scenario.coordinates(), 9);
  amsim::sim::Sample s;
  for (amsim::VecN* v : {&s.xi, &s.xi_dot, &s.xi_ref, &s.e, &s.u, &s.f_hat, &s.f, &s.s}) *v = amsim::VecN::Zero(9);
  s.t = 0.5;
  s.xi << 0.3, -1.2, 6.1, 0.2, -0.15, 1.1, 0.7, -0.4, 1.3;
  const json tf = json::parse(fg::transformsPayload(vehicle, s, "abc"));
  const auto poses = worldPoses(tf);
  const amsim::sim::TreeModel model(*scenario.urdf->tree);
  amsim::sim::TreePoses expected;
  model.poses(s.xi, expected);
  ASSERT_EQ(expected.bodies, 4);
  const char* bodies[] = {"abc/base_link", "abc/upper_arm", "abc/wrist", "abc/forearm"};
  for (int k = 0; k < 4; ++k) {
    ASSERT_TRUE(poses.count(bodies[k])) << bodies[k];
    expectNear(poses.at(bodies[k]).p, expected.position[k]);
    expectNear(poses.at(bodies[k]).R, expected.rotation[k]);
  }
  const auto& merged = model.tree().bodies[3].fixed_frames;
  ASSERT_EQ(merged.size(), 1u);
  ASSERT_TRUE(poses.count("abc/gripper"));
  expectNear(poses.at("abc/gripper").p, expected.position[3] + expected.rotation[3] * merged[0].translation);
  expectNear(poses.at("abc/base").p, expected.position[0]);
  EXPECT_TRUE(poses.count("abc/reference"));
  EXPECT_EQ(tf["transforms"].size(), 7u);  // 4 bodies, base, gripper, reference

  const json state = json::parse(fg::statePayload(s, vehicle.coordinateNames()));
  EXPECT_EQ(state["xi"]["wrist_pitch"], 1.3);
  EXPECT_EQ(state["xi"].size(), 9u);
  const json schema = json::parse(fg::schemaText(fg::Topic::kControl, vehicle));
  EXPECT_TRUE(schema["properties"]["u"]["properties"].contains("shoulder_pitch"));
  checkSchema(schema, "amsim.Control");
}

// The scene draws the URDF's own shapes on the body frames: dual_arm's base box and its
// four link cylinders, sized as the file says.
TEST(FoxgloveMessages, AUrdfVehiclesSceneHasItsShapes) {
  const fg::Vehicle vehicle(urdfScenario("dual_arm.urdf"));
  const json scene = json::parse(fg::scenePayload(vehicle, "abc", 0.0));
  std::map<std::string, json> byId;
  for (const auto& e : scene["entities"]) byId[e["id"]] = e;
  ASSERT_EQ(byId.size(), 6u);  // body, 4 links, reference
  const json& body = byId.at("abc/body");
  EXPECT_EQ(body["frame_id"], "abc/base_link");
  ASSERT_EQ(body["cubes"].size(), 1u);
  EXPECT_EQ(body["cubes"][0]["size"], (json{{"x", 0.5}, {"y", 0.5}, {"z", 0.1}}));
  const json& upper = byId.at("abc/left_upper");
  ASSERT_EQ(upper["cylinders"].size(), 1u);
  EXPECT_DOUBLE_EQ(upper["cylinders"][0]["size"]["x"].get<double>(), 0.024);
  EXPECT_DOUBLE_EQ(upper["cylinders"][0]["size"]["z"].get<double>(), 0.12);
  checkSchema(json::parse(fg::schemaText(fg::Topic::kScene, vehicle)), "scene");
}

// The paper vehicle keeps its drawing: a box and four rotor discs on base_link, the links.
TEST(FoxgloveMessages, ThePaperVehiclesSceneIsUnchanged) {
  const fg::Vehicle vehicle{amsim::sim::Scenario{}};
  const json scene = json::parse(fg::scenePayload(vehicle, "abc", 0.0));
  ASSERT_EQ(scene["entities"].size(), 4u);
  EXPECT_EQ(scene["entities"][0]["id"], "abc/body");
  EXPECT_EQ(scene["entities"][0]["cubes"].size(), 1u);
  EXPECT_EQ(scene["entities"][0]["cylinders"].size(), 4u);
  EXPECT_EQ(scene["entities"][1]["frame_id"], "abc/link1");
  EXPECT_EQ(scene["entities"][2]["frame_id"], "abc/link2");
  EXPECT_EQ(scene["entities"][3]["id"], "abc/reference");
  EXPECT_EQ(fg::schemaText(fg::Topic::kState, vehicle), fg::schemaText(fg::Topic::kState));
}
