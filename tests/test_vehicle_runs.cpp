// Closed-loop runs of URDF vehicles: the shipped model scenarios track their references
// with ANFTSMC+NDO, the tree path runs the paper's vehicle as the closed form does, a step
// allocates nothing, and a run replays bit-identically.
#include "server/io/scenario_json.hpp"
#include "sim/runner.hpp"
#include "sim/simulation.hpp"
#include "tests/support/allocation_counter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

namespace amsim::sim {
namespace {

std::string modelPath(const std::string& name) { return std::string(AMSIM_MODELS_DIR) + "/" + name; }

// A models/ scenario file, read as `amsim run --scenario` reads it.
Scenario modelScenario(const std::string& file) {
  std::ifstream in(modelPath(file));
  nlohmann::json doc = nlohmann::json::parse(in);
  io::resolveScenarioPaths(doc, AMSIM_MODELS_DIR);
  return io::scenarioFromJson(doc, io::ScenarioReadOptions{.read_files = true});
}

bool sameCoefficients(const VecN& a, const VecN& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

class ShippedModel : public testing::TestWithParam<std::pair<const char*, int>> {};

// Every coordinate ends inside its settling band (2 cm, 0.02 rad) and stays there, which
// the paper's own vehicle does not manage on q2 (docs/reproduction.md).
TEST_P(ShippedModel, TracksItsReferenceWithAnftsmcAndTheObserver) {
  const auto [file, coordinates] = GetParam();
  const Scenario s = modelScenario(file);
  ASSERT_EQ(s.coordinates(), coordinates);
  EXPECT_EQ(s.controllerType(), control::ControllerType::kAnftsmc);
  EXPECT_TRUE(s.controller.observer.enabled);
  const RunResult r = runScenario(s);
  ASSERT_EQ(r.status, RunStatus::kFinished) << r.message;
  const std::vector<std::string> names = coordinateNames(s);
  ASSERT_EQ(r.metrics.coordinates.size(), static_cast<std::size_t>(coordinates));
  for (int i = 0; i < coordinates; ++i) {
    const CoordinateMetrics& c = r.metrics.coordinates[i];
    EXPECT_LT(std::abs(c.final), s.metrics.settling_tolerance[i]) << file << " " << names[i];
    EXPECT_TRUE(std::isfinite(c.settling_time)) << file << " " << names[i] << " never settles";
    EXPECT_LT(c.settling_time, 1.0) << file << " " << names[i];
  }
}

INSTANTIATE_TEST_SUITE_P(Models, ShippedModel,
                         testing::Values(std::pair{"arm3_pyp.json", 9}, std::pair{"dual_arm.json", 10}));

// The presets arm3-pyp and dual-arm are the model files, their URDF inline: the same runs.
TEST(ModelPresets, RunAsTheirModelFilesDo) {
  for (const auto& [preset, file] : {std::pair{"arm3-pyp", "arm3_pyp.json"}, std::pair{"dual-arm", "dual_arm.json"}}) {
    Scenario from_preset = io::presetScenario(preset);
    Scenario from_file = modelScenario(file);
    ASSERT_TRUE(from_preset.urdf && from_preset.urdf->path.empty()) << preset << ": the URDF is inline";
    std::ifstream urdf(from_file.urdf->path);
    std::ostringstream text;
    text << urdf.rdbuf();
    EXPECT_EQ(from_preset.urdf->text, text.str()) << preset << ": the file models/ ships";
    from_preset.duration = from_file.duration = 0.5;
    Simulation a(from_preset), b(from_file);
    for (int k = 0; k < 5000; ++k) {
      ASSERT_TRUE(a.advance() && b.advance());
      ASSERT_TRUE(sameCoefficients(a.sample().xi, b.sample().xi) && sameCoefficients(a.sample().u, b.sample().u))
          << preset << " at step " << k;
    }
  }
}

// The paper's vehicle as a tree (not the closed form): the same closed loop, so the same
// samples to rounding. With the implicit law, started on the reference: the explicit law
// at dt = 1e-4 s chatters (its switching gain times dt / l is far above one,
// docs/model.md), which amplifies a 1e-17 difference by 1e6 in 100 steps, and the paper's
// start (6 m below the reference) drives controls of 4e5; both would compare the loop's
// sensitivity, not the models.
TEST(TreeVehicle, RunsThePaperVehicleAsTheClosedFormDoes) {
  Scenario closed = modelScenario("paper_urdf.json");
  ASSERT_TRUE(closed.closedForm());
  closed.xi0 = closed.reference.at(0.0).pos;
  closed.xi_dot0 = closed.reference.at(0.0).vel;
  closed.controller.discretization = control::Discretization::kImplicit;
  Scenario tree = closed;
  tree.urdf->closed_form = false;
  ASSERT_FALSE(tree.closedForm());
  Simulation a(closed), b(tree);
  double worst = 0.0, worst_u = 0.0;
  for (int k = 0; k < 10000; ++k) {
    ASSERT_TRUE(a.advance());
    ASSERT_TRUE(b.advance());
    const double scale = 1.0 + a.sample().xi.cwiseAbs().maxCoeff();
    worst = std::max(worst, (a.sample().xi - b.sample().xi).cwiseAbs().maxCoeff() / scale);
    const double u_scale = 1.0 + a.sample().u.cwiseAbs().maxCoeff();
    worst_u = std::max(worst_u, (a.sample().u - b.sample().u).cwiseAbs().maxCoeff() / u_scale);
  }
  EXPECT_LT(worst, 1e-14) << "closed form and tree drift apart (xi)";
  EXPECT_LT(worst_u, 1e-12) << "closed form and tree drift apart (u)";
}

TEST(TreeVehicle, AdvanceNeverAllocates) {
  for (const char* file : {"arm3_pyp.json", "dual_arm.json"}) {
    for (bool implicit : {false, true}) {
      Scenario s = modelScenario(file);
      if (implicit) s.controller.discretization = control::Discretization::kImplicit;
      Simulation sim(s);
      bool ok = true;
      long allocations = 0;
      {
        test::AllocationCounter counter;
        for (int k = 0; k < 500 && ok; ++k) ok = sim.advance();
        allocations = counter.count();
      }
      EXPECT_TRUE(ok) << file << ": " << sim.divergenceReason();
      EXPECT_EQ(allocations, 0) << file << " over 500 steps";
    }
  }
}

TEST(TreeVehicle, TheSameScenarioAndCommandsReplayBitIdentically) {
  const Scenario s = modelScenario("dual_arm.json");
  Simulation a(s), b(s);
  control::ControllerGains changed = s.controller.gains;
  std::get<control::Anftsmc::Gains>(changed).k[9] = 80.0;  // right_elbow
  for (int k = 1; k <= 3000; ++k) {
    if (k == 1000) a.queueGains(changed), b.queueGains(changed);
    ASSERT_TRUE(a.advance());
    ASSERT_TRUE(b.advance());
    const Sample &x = a.sample(), &y = b.sample();
    ASSERT_TRUE(sameCoefficients(x.xi, y.xi) && sameCoefficients(x.u, y.u) && sameCoefficients(x.f_hat, y.f_hat))
        << "at step " << k;
  }
}

}  // namespace
}  // namespace amsim::sim
