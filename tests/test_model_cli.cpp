// `amsim model` (the real binary, through a pipe) against MuJoCo's evaluation of the same
// vehicle: M, C xi_dot and G to 1e-9 relative at random states.
#include "server/io/scenario_json.hpp"
#include "support/model_checks.hpp"
#include "support/mujoco_oracle.hpp"
#include "support/random.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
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
    Mat8 M;
    Vec8 C, G;
    for (int i = 0; i < kDof; ++i) {
      for (int j = 0; j < kDof; ++j) M(i, j) = lines[k]["M"][i][j].get<double>();
      C[i] = lines[k]["C_xidot"][i].get<double>();
      G[i] = lines[k]["G"][i].get<double>();
    }
    EXPECT_LT(relativeError(M, M_ref), 1e-9) << "state " << k;
    EXPECT_LT(relativeError(C, C_ref), 1e-9) << "state " << k;
    EXPECT_LT(relativeError(G, G_ref), 1e-9) << "state " << k;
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

}  // namespace
}  // namespace amsim
