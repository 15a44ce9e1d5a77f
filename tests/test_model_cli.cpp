// `amsim model` (the real binary, through a pipe) against MuJoCo's evaluation of the same
// vehicle: M, C xi_dot and G to 1e-9 relative at random states, for the paper's vehicle
// (closed form) and for URDF scenarios (the tree, 6 + n coordinates); its errors and
// --names; and `amsim run` on a URDF scenario (the paper's vehicle bit-identical to the
// `paper` preset, any other refused).
#include "server/io/scenario_json.hpp"
#include "server/io/urdf_model.hpp"
#include "support/model_checks.hpp"
#include "support/mujoco_oracle.hpp"
#include "support/random.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

namespace amsim {
namespace {

using nlohmann::json;

using test::relativeError;

// Per test: ctest runs these tests as separate processes at the same time.
std::string temporaryPath(const std::string& name) {
  return testing::TempDir() + "amsim_model_cli_" +
         testing::UnitTest::GetInstance()->current_test_info()->name() + "_" + name;
}

// Runs `amsim model` on the states and returns its output lines.
std::vector<json> runModelCommand(const std::string& scenario_file, const std::vector<std::pair<Vec8, Vec8>>& states) {
  const std::string in_path = temporaryPath("in.jsonl"), out_path = temporaryPath("out.jsonl");
  {
    std::ofstream in(in_path);
    for (const auto& [xi, xi_dot] : states) {
      json line = {{"xi", json::array()}, {"xi_dot", json::array()}};
      for (int i = 0; i < kDof; ++i) line["xi"].push_back(xi[i]), line["xi_dot"].push_back(xi_dot[i]);
      in << line.dump() << "\n";
    }
  }
  const std::string command = std::string(AMSIM_BINARY) + " model --scenario " + scenario_file + " < " + in_path +
                              " > " + out_path;
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  std::vector<json> lines;
  std::ifstream out(out_path);
  std::string line;
  while (std::getline(out, line)) lines.push_back(json::parse(line));
  return lines;
}

// One output line of `amsim model` (6 + n of everything) against reference terms, to 1e-9.
void expectLineEquals(const json& line, const MatN& M_ref, const VecN& C_ref, const VecN& G_ref,
                      std::size_t state) {
  const int n = static_cast<int>(C_ref.size());
  const auto size = static_cast<std::size_t>(n);
  ASSERT_EQ(line["M"].size(), size) << "state " << state;
  ASSERT_EQ(line["C_xidot"].size(), size) << "state " << state;
  ASSERT_EQ(line["G"].size(), size) << "state " << state;
  MatN M(n, n);
  VecN C(n), G(n);
  for (int i = 0; i < n; ++i) {
    ASSERT_EQ(line["M"][i].size(), size) << "state " << state;
    for (int j = 0; j < n; ++j) M(i, j) = line["M"][i][j].get<double>();
    C[i] = line["C_xidot"][i].get<double>();
    G[i] = line["G"][i].get<double>();
  }
  EXPECT_LT(relativeError(M, M_ref), 1e-9) << "state " << state;
  EXPECT_LT(relativeError(C, C_ref), 1e-9) << "state " << state;
  EXPECT_LT(relativeError(G, G_ref), 1e-9) << "state " << state;
}

void expectAgreesWithMujoco(const sim::ModelParams& params, const std::string& scenario_file, unsigned seed) {
  test::Random rnd(seed);
  std::vector<std::pair<Vec8, Vec8>> states;
  for (int k = 0; k < 50; ++k) states.emplace_back(rnd.positions(), rnd.velocities());
  const std::vector<json> lines = runModelCommand(scenario_file, states);
  ASSERT_EQ(lines.size(), states.size());
  test::MujocoOracle oracle(params);
  for (std::size_t k = 0; k < states.size(); ++k) {
    Mat8 M_ref;
    Vec8 C_ref, G_ref;
    oracle.evaluate(states[k].first, states[k].second, M_ref, C_ref, G_ref);
    expectLineEquals(lines[k], M_ref, C_ref, G_ref, k);
  }
}

TEST(ModelCommand, AgreesWithMujocoOnThePaperVehicle) {
  // MuJoCo needs a non-zero axial inertia for a moving body; the rest is the paper's.
  sim::Scenario s = io::presetScenario("paper");
  s.model.links[0].inertia.z() = 1e-7;
  s.model.links[1].inertia.z() = 1e-9;
  const std::string file = temporaryPath("paper.json");
  std::ofstream(file) << io::scenarioToJson(s).dump();
  expectAgreesWithMujoco(s.model, file, 11);
}

TEST(ModelCommand, AgreesWithMujocoOnRandomVehicles) {
  test::Random rnd(12);
  for (int vehicle = 0; vehicle < 3; ++vehicle) {
    sim::Scenario s = io::presetScenario("paper");
    s.model = rnd.modelParams();
    const std::string file = temporaryPath("vehicle.json");
    std::ofstream(file) << io::scenarioToJson(s).dump();
    expectAgreesWithMujoco(s.model, file, 20 + vehicle);
  }
}

TEST(ModelCommand, ReportsABadLineAndKeepsGoing) {
  const std::string in_path = temporaryPath("bad.jsonl"), out_path = temporaryPath("bad_out.jsonl");
  std::ofstream(in_path) << "{\"xi\": [0,0,0,0,0,0,0,0], \"xi_dot\": [0,0,0,0,0,0,0,0]}\n"
                         << "{\"xi\": [0,0,0], \"xi_dot\": [0,0,0,0,0,0,0,0]}\n"
                         << "not json\n"
                         << "{\"xi\": [0,0,0,0,0,0,0,0], \"xi_dot\": [0,0,0,0,0,0,0,\"a\"]}\n"
                         << "{\"xi\": [0,0,0,0,0,0,0,0], \"xi_dot\": [0,0,0,0,0,0,0,0]}\n";
  const std::string command =
      std::string(AMSIM_BINARY) + " model --scenario paper < " + in_path + " > " + out_path + " 2>/dev/null";
  const int status = std::system(command.c_str());
  EXPECT_EQ(WEXITSTATUS(status), 2);
  std::ifstream out(out_path);
  std::vector<json> lines;
  std::string line;
  while (std::getline(out, line)) lines.push_back(json::parse(line));
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_TRUE(lines[0].contains("M"));
  EXPECT_EQ(lines[1]["error"]["path"], "xi");
  EXPECT_EQ(lines[2]["error"]["code"], "invalid_json");
  EXPECT_EQ(lines[3]["error"]["path"], "xi_dot.7");
  EXPECT_EQ(lines[3]["error"]["line"], 4);
  EXPECT_TRUE(lines[4].contains("G"));
}


// ------------------------------------------------------------------- URDF scenarios

std::string modelsDir() { return AMSIM_MODELS_DIR; }

std::string readAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

struct Command {
  int exit_code = -1;
  std::string out, err;
};

// Runs `amsim ARGS` (in `directory` when given) with `input` on stdin.
Command runAmsim(const std::string& args, const std::string& input = "", const std::string& directory = "") {
  const std::string in_path = temporaryPath("cmd_in"), out_path = temporaryPath("cmd_out"),
                    err_path = temporaryPath("cmd_err");
  std::ofstream(in_path) << input;
  const std::string command = (directory.empty() ? "" : "cd " + directory + " && ") + std::string(AMSIM_BINARY) + " " +
                              args + " < " + in_path + " > " + out_path + " 2> " + err_path;
  const int status = std::system(command.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, readAll(out_path), readAll(err_path)};
}

std::vector<json> jsonLines(const std::string& text) {
  std::vector<json> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) lines.push_back(json::parse(line));
  return lines;
}

json stateLine(const VecN& xi, const VecN& xi_dot) {
  json line = {{"xi", json::array()}, {"xi_dot", json::array()}};
  for (int i = 0; i < xi.size(); ++i) line["xi"].push_back(xi[i]), line["xi_dot"].push_back(xi_dot[i]);
  return line;
}

// `amsim model --scenario <models/NAME.json>` against MuJoCo's model of models/<urdf>.
void expectTreeScenarioAgreesWithMujoco(const std::string& scenario, const std::string& urdf, int coordinates,
                                        unsigned seed) {
  const sim::RigidBodyTree tree = io::loadUrdfFile(modelsDir() + "/" + urdf);
  test::TreeMujocoOracle oracle(tree);
  ASSERT_EQ(oracle.coordinates(), coordinates);
  test::Random rnd(seed);
  std::vector<std::pair<VecN, VecN>> states;
  std::string input;
  for (int k = 0; k < 30; ++k) {
    states.emplace_back(rnd.positions(coordinates), rnd.velocities(coordinates, 2.0));
    input += stateLine(states.back().first, states.back().second).dump() + "\n";
  }
  const Command c = runAmsim("model --scenario " + modelsDir() + "/" + scenario, input);
  ASSERT_EQ(c.exit_code, 0) << c.err;
  const std::vector<json> lines = jsonLines(c.out);
  ASSERT_EQ(lines.size(), states.size());
  for (std::size_t k = 0; k < states.size(); ++k) {
    MatN M_ref;
    VecN C_ref, G_ref;
    oracle.evaluate(states[k].first, states[k].second, M_ref, C_ref, G_ref);
    expectLineEquals(lines[k], M_ref, C_ref, G_ref, k);
  }
}

TEST(ModelCommand, Arm3ScenarioAgreesWithMujoco) {
  expectTreeScenarioAgreesWithMujoco("arm3_pyp.json", "arm3_pyp.urdf", 9, 31);
}

TEST(ModelCommand, DualArmScenarioAgreesWithMujoco) {
  expectTreeScenarioAgreesWithMujoco("dual_arm.json", "dual_arm.urdf", 10, 32);
}

TEST(ModelCommand, NamesPrintsTheCoordinates) {
  const Command paper = runAmsim("model --scenario paper --names");
  ASSERT_EQ(paper.exit_code, 0) << paper.err;
  EXPECT_EQ(json::parse(paper.out), json({"x", "y", "z", "phi", "theta", "psi", "q1", "q2"}));
  const Command arm = runAmsim("model --scenario " + modelsDir() + "/arm3_pyp.json --names");
  ASSERT_EQ(arm.exit_code, 0) << arm.err;
  EXPECT_EQ(json::parse(arm.out),
            json({"x", "y", "z", "phi", "theta", "psi", "shoulder_pitch", "wrist_yaw", "wrist_pitch"}));
  const Command dual = runAmsim("model --scenario " + modelsDir() + "/dual_arm.json --names");
  ASSERT_EQ(dual.exit_code, 0) << dual.err;
  EXPECT_EQ(json::parse(dual.out).size(), 10u);
}

TEST(ModelCommand, AWrongLengthNamesTheLineTheFieldAndTheExpectedLength) {
  const std::string eight = "[0,0,0,0,0,0,0,0]", nine = "[0,0,0,0,0,0,0.1,0.2,0.3]";
  const std::string input = "{\"xi\": " + nine + ", \"xi_dot\": " + nine + "}\n" +  // fine
                            "{\"xi\": " + eight + ", \"xi_dot\": " + nine + "}\n" +
                            "{\"xi\": " + nine + ", \"xi_dot\": " + eight + "}\n" +
                            "{\"xi\": " + nine + "}\n";
  const Command c = runAmsim("model --scenario " + modelsDir() + "/arm3_pyp.json", input);
  EXPECT_EQ(c.exit_code, 2);
  const std::vector<json> lines = jsonLines(c.out);
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0]["M"].size(), 9u);
  EXPECT_EQ(lines[1]["error"]["path"], "xi");
  EXPECT_EQ(lines[1]["error"]["line"], 2);
  EXPECT_NE(lines[1]["error"]["message"].get<std::string>().find("expected an array of 9 numbers"), std::string::npos)
      << lines[1];
  EXPECT_NE(lines[1]["error"]["message"].get<std::string>().find("got 8"), std::string::npos) << lines[1];
  EXPECT_EQ(lines[2]["error"]["path"], "xi_dot");
  EXPECT_EQ(lines[2]["error"]["line"], 3);
  EXPECT_EQ(lines[3]["error"]["path"], "xi_dot");
  EXPECT_EQ(lines[3]["error"]["code"], "missing_field");
  EXPECT_NE(c.err.find("amsim model: line 2: xi: expected an array of 9 numbers"), std::string::npos) << c.err;
  // The paper's vehicle still takes 8.
  const Command paper = runAmsim("model --scenario paper", "{\"xi\": " + nine + ", \"xi_dot\": " + nine + "}\n");
  EXPECT_EQ(paper.exit_code, 2);
  EXPECT_NE(paper.err.find("line 1: xi: expected an array of 8 numbers"), std::string::npos) << paper.err;
}

TEST(ModelCommand, AUrdfPathFromSetIsRelativeToTheWorkingDirectory) {
  const Command c = runAmsim("model --scenario paper --set model.urdf=dual_arm.urdf --names", "", modelsDir());
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_EQ(json::parse(c.out).size(), 10u);
  // From elsewhere the same relative path is not there.
  const Command elsewhere = runAmsim("model --scenario paper --set model.urdf=dual_arm.urdf --names", "", testing::TempDir());
  EXPECT_EQ(elsewhere.exit_code, 2);
  EXPECT_NE(elsewhere.err.find("[field model.urdf]"), std::string::npos) << elsewhere.err;
  EXPECT_NE(elsewhere.err.find("dual_arm.urdf"), std::string::npos) << elsewhere.err;
}

TEST(ModelCommand, BadUrdfScenariosAreErrorsNamingTheField) {
  struct Case {
    std::string args, expected;
  };
  const std::string bad_urdf = temporaryPath("zero_mass.urdf");
  std::ofstream(bad_urdf) << "<robot name='r'><link name='base'><inertial><mass value='1'/>"
                             "<inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' izz='1'/></inertial></link>"
                             "<joint name='j' type='continuous'><parent link='base'/><child link='arm'/></joint>"
                             "<link name='arm'><inertial><mass value='0'/>"
                             "<inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' izz='1'/></inertial></link></robot>";
  for (const Case& c : {
           Case{"--set model.urdf=" + testing::TempDir() + "/no_such_file.urdf", "no_such_file.urdf"},
           Case{"--set model.urdf=" + bad_urdf, "zero_mass.urdf"},
           Case{"--set model.urdf=" + bad_urdf + " --set model.links.0.mass=1",
                "model.links: cannot be combined with model.urdf"},
           Case{"--set model.urdf=" + bad_urdf + " --set 'model.urdf_text=\"<robot/>\"'",
                "not both"},
       }) {
    const Command r = runAmsim("model --scenario paper " + c.args + " --names");
    EXPECT_EQ(r.exit_code, 2) << c.args;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << c.args << ": " << r.err;
    EXPECT_NE(r.err.find("[field model."), std::string::npos) << c.args << ": " << r.err;
  }
}

// Any URDF vehicle runs: its metrics, CSV columns and compare rows are its joints.
TEST(RunCommand, RunsAndComparesAUrdfVehicle) {
  const std::string csv = temporaryPath("arm3.csv");
  const Command run = runAmsim("run --scenario " + modelsDir() + "/arm3_pyp.json --set duration=0.2 --json --out " + csv);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json result = json::parse(run.out);
  EXPECT_EQ(result.at("status"), "finished");
  EXPECT_EQ(result.at("rms").size(), 9u);
  EXPECT_TRUE(result.at("rms").contains("wrist_yaw")) << result.at("rms");
  const std::string header = readAll(csv).substr(0, readAll(csv).find('\n'));
  EXPECT_NE(header.find(",wrist_pitch [rad],"), std::string::npos) << header;
  EXPECT_NE(header.find(",u_shoulder_pitch [N m],"), std::string::npos) << header;

  const Command compare = runAmsim("compare --scenario " + modelsDir() + "/dual_arm.json --set duration=0.2");
  ASSERT_EQ(compare.exit_code, 0) << compare.err;
  EXPECT_NE(compare.out.find("| right_elbow (rad) |"), std::string::npos) << compare.out;
  EXPECT_EQ(compare.out.find("paper ANFTSMC"), std::string::npos) << "the paper's Table 2 is for its vehicle only";
}

TEST(RunCommand, ThePaperUrdfRunsBitIdenticallyToThePaperPreset) {
  const std::string a = temporaryPath("preset.csv"), b = temporaryPath("urdf.csv");
  for (const char* controller : {"anftsmc", "smc"}) {
    const Command preset = runAmsim(std::string("run --scenario paper --set duration=0.5 --controller ") + controller +
                                    " --out " + a + " --json");
    const Command urdf = runAmsim("run --scenario " + modelsDir() + "/paper_urdf.json --set duration=0.5 --controller " +
                                  controller + " --out " + b + " --json");
    ASSERT_EQ(preset.exit_code, 0) << preset.err;
    ASSERT_EQ(urdf.exit_code, 0) << urdf.err;
    const std::string csv_a = readAll(a), csv_b = readAll(b);
    EXPECT_GT(csv_a.size(), 1000u);
    EXPECT_TRUE(csv_a == csv_b) << controller << ": the CSVs differ";
    json ja = json::parse(preset.out), jb = json::parse(urdf.out);
    EXPECT_EQ(ja["scenario"], "paper");
    EXPECT_EQ(jb["scenario"], "paper-urdf");
    ja.erase("scenario"), jb.erase("scenario");
    EXPECT_EQ(ja.dump(), jb.dump()) << controller;
  }
}

}  // namespace
}  // namespace amsim
