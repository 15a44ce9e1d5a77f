// Benchmarks of the simulation core (targets: model evaluation <= 0.5 us, one
// ANFTSMC+NDO RK4 closed-loop step <= 2 us, the 100,000-step paper scenario <= 0.2 s),
// the pieces a step is made of, and MuJoCo on the same vehicle for comparison; the general
// tree model on the shipped models (n = 2, 3, 4, 7, 14) against MuJoCo on the same trees
// (target: the tree's evaluation <= 0.5x MuJoCo's mj_fwdPosition + mj_fwdVelocity).
// Run: build/bench/bench_core (see docs/performance.md).
#include "control/anftsmc.hpp"
#include "control/observer.hpp"
#include "sim/integrator.hpp"
#include "sim/model.hpp"
#include "sim/plant.hpp"
#include "sim/runner.hpp"
#include "sim/simulation.hpp"
#include "sim/tree_model.hpp"
#include "server/io/urdf_model.hpp"

#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <random>

#ifdef AMSIM_BENCH_MUJOCO
#include "support/mujoco_oracle.hpp"

#include <mujoco/mujoco.h>

#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <unistd.h>
#endif

namespace amsim::sim {
namespace {

// A fixed set of states along the paper's flight envelope, cycled so that no single
// input gets special treatment from the branch predictor or the caches.
struct StatePool {
  static constexpr int kSize = 64;
  std::array<Vec8, kSize> xi, xi_dot;
  StatePool() {
    std::mt19937_64 gen(42);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int k = 0; k < kSize; ++k) {
      for (int i = 0; i < kDof; ++i) {
        xi[k][i] = (i >= 3 && i <= 4 ? 0.5 : 2.0) * u(gen);
        xi_dot[k][i] = 2.0 * u(gen);
      }
    }
  }
};

const StatePool& pool() {
  static const StatePool p;
  return p;
}

// ------------------------------------------------------------------ the model

void BM_ModelEvaluate(benchmark::State& state) {
  const Model model;
  const StatePool& p = pool();
  Dynamics d;
  int k = 0;
  for (auto _ : state) {
    model.evaluate(p.xi[k], p.xi_dot[k], d);
    benchmark::DoNotOptimize(d);
    k = (k + 1) % StatePool::kSize;
  }
}
BENCHMARK(BM_ModelEvaluate);

// One derivative of the plant: the model plus the Cholesky solve for xi_ddot.
void BM_PlantDerivative(benchmark::State& state) {
  const Model model;
  const Disturbance disturbance = paperDisturbance();
  const VehicleModel vehicle(model);
  const VecN u = VecN::Constant(kDof, 0.5);
  const PlantSystem system{vehicle, disturbance, u};
  const StatePool& p = pool();
  PlantState x, dxdt;
  int k = 0;
  for (auto _ : state) {
    Eigen::Map<Vec8>(x.data()) = p.xi[k];
    Eigen::Map<Vec8>(x.data() + kDof) = p.xi_dot[k];
    system(x, dxdt, 0.1 * k);
    benchmark::DoNotOptimize(dxdt);
    k = (k + 1) % StatePool::kSize;
  }
}
BENCHMARK(BM_PlantDerivative);

// -------------------------------------------------------- the control laws alone

control::ControlInput controlInput(const Model& model, int k) {
  const StatePool& p = pool();
  control::ControlInput in;
  in.xi = p.xi[k];
  in.xi_dot = p.xi_dot[k];
  in.ref = paperReference().at(0.01 * k);
  Dynamics d;
  model.evaluate(in.xi, in.xi_dot, d);
  in.nominal.M = 0.8 * d.M;
  in.nominal.C_xidot = 0.8 * d.C_xidot;
  in.nominal.G = 0.8 * d.G;
  return in;
}

template <class Law>
void BM_ControlLaw(benchmark::State& state) {
  const Model model;
  std::array<control::ControlInput, StatePool::kSize> inputs;
  for (int k = 0; k < StatePool::kSize; ++k) inputs[k] = controlInput(model, k);
  Law law;
  int k = 0;
  for (auto _ : state) {
    control::ControlOutput out = law.update(inputs[k], 1e-4);
    benchmark::DoNotOptimize(out);
    k = (k + 1) % StatePool::kSize;
  }
}
BENCHMARK(BM_ControlLaw<control::Anftsmc>)->Name("BM_ControlLaw/anftsmc");
BENCHMARK(BM_ControlLaw<control::Nftsmc>)->Name("BM_ControlLaw/nftsmc");
BENCHMARK(BM_ControlLaw<control::Smc>)->Name("BM_ControlLaw/smc");

void BM_ObserverUpdate(benchmark::State& state) {
  const Model model;
  std::array<control::ControlInput, StatePool::kSize> inputs;
  for (int k = 0; k < StatePool::kSize; ++k) inputs[k] = controlInput(model, k);
  control::DisturbanceObserver observer(control::DisturbanceObserver::gainForBandwidth(inputs[0].nominal.M, 20.0));
  observer.reset(Vec8::Zero());
  const Vec8 u = Vec8::Constant(0.3);
  int k = 0;
  for (auto _ : state) {
    observer.update(inputs[k].xi_dot, inputs[k].nominal, u, 1e-4);
    benchmark::DoNotOptimize(observer.internalState());
    k = (k + 1) % StatePool::kSize;
  }
}
BENCHMARK(BM_ObserverUpdate);

// ------------------------------------------------------------ one plant interval

void BM_PlantInterval(benchmark::State& state) {
  IntegratorSettings settings;
  settings.type = static_cast<IntegratorType>(state.range(0));
  const Model model;
  const Disturbance disturbance = paperDisturbance();
  const VehicleModel vehicle(model);
  const VecN u = VecN::Zero(kDof);
  const PlantSystem system{vehicle, disturbance, u};
  PlantIntegrator integrator(settings);
  const StatePool& p = pool();
  PlantState x, dxdt;
  int k = 0;
  double substeps = 0;
  for (auto _ : state) {
    Eigen::Map<Vec8>(x.data()) = p.xi[k];
    Eigen::Map<Vec8>(x.data() + kDof) = p.xi_dot[k];
    system(x, dxdt, 0.0);
    integrator.advance(system, x, dxdt, 0.0, 1e-4);
    substeps += integrator.lastSubsteps();
    benchmark::DoNotOptimize(x);
    k = (k + 1) % StatePool::kSize;
  }
  state.counters["substeps"] = benchmark::Counter(substeps, benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_PlantInterval)->Arg(0)->Arg(1)->ArgNames({"dopri5"});

// ------------------------------------------------------- one closed-loop step

Scenario stepScenario(control::ControllerType type, IntegratorType integrator) {
  Scenario s;  // the paper scenario
  s.controller.gains = control::defaultGains(type);
  s.controller.observer.enabled = type == control::ControllerType::kAnftsmc;
  s.integrator.type = integrator;
  s.duration = std::numeric_limits<double>::infinity();
  return s;
}

// Simulation::advance() once per iteration from t = 0 on; a run that diverges (the
// baselines lose joint 2 eventually) starts over outside the timed region. Returns the
// simulation as it ended, for the counters.
std::optional<Simulation> timeSteps(benchmark::State& state, const Scenario& scenario) {
  std::optional<Simulation> sim(std::in_place, scenario);
  std::uint64_t restarts = 0;
  for (auto _ : state) {
    if (!sim->advance()) {
      state.PauseTiming();
      sim.emplace(scenario);
      ++restarts;
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(sim->sample());
  }
  state.counters["restarts"] = static_cast<double>(restarts);
  return sim;
}

// The paper's run, per controller and integrator.
void BM_Step(benchmark::State& state) {
  const auto type = static_cast<control::ControllerType>(state.range(0));
  const auto integrator = static_cast<IntegratorType>(state.range(1));
  const Scenario scenario = stepScenario(type, integrator);
  const std::optional<Simulation> sim = timeSteps(state, scenario);
  state.counters["sim_t_end"] = sim->time();
  state.SetLabel(std::string(control::controllerName(type)) +
                 (integrator == IntegratorType::kRk4 ? "+rk4" : "+dopri5"));
}
BENCHMARK(BM_Step)
    ->ArgsProduct({{0, 1, 2}, {0, 1}})
    ->ArgNames({"controller", "dopri5"});

// ---------------------------------------------------------- the paper scenario

void BM_PaperScenario(benchmark::State& state) {
  const Scenario paper;  // 10 s, dt = 1e-4, RK4, ANFTSMC + NDO
  std::uint64_t steps = 0;
  for (auto _ : state) {
    const RunResult r = runScenario(paper);
    if (r.status != RunStatus::kFinished) state.SkipWithError(r.message.c_str());
    steps = r.steps;
    benchmark::DoNotOptimize(r);
  }
  state.counters["steps"] = static_cast<double>(steps);
}
BENCHMARK(BM_PaperScenario)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

// ---------------------------------------------------- the general tree model

// The shipped models by size. The paper's links get a tiny axial inertia (as for MuJoCo,
// which rejects zero), so that both sides time the same tree.
constexpr std::array<const char*, 5> kTreeModels = {"paper.urdf", "arm3_pyp.urdf", "dual_arm.urdf", "arm7.urdf",
                                                    "dual_arm7.urdf"};

RigidBodyTree benchTree(int which) {
  RigidBodyTree t = io::loadUrdfFile(std::string(AMSIM_MODELS_DIR) + "/" + kTreeModels[which]);
  if (which == 0) {
    t.bodies[1].inertia(2, 2) = 1e-7;
    t.bodies[2].inertia(2, 2) = 1e-9;
  }
  return t;
}

// States along the same envelope as the 8-coordinate pool, for 6 + n coordinates.
struct TreeStatePool {
  static constexpr int kSize = 64;
  std::array<VecN, kSize> xi, xi_dot, force;
  explicit TreeStatePool(int coordinates) {
    std::mt19937_64 gen(42);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int k = 0; k < kSize; ++k) {
      xi[k].resize(coordinates);
      xi_dot[k].resize(coordinates);
      force[k].resize(coordinates);
      for (int i = 0; i < coordinates; ++i) {
        xi[k][i] = (i >= 3 && i <= 4 ? 0.5 : 2.0) * u(gen);
        xi_dot[k][i] = 2.0 * u(gen);
        force[k][i] = u(gen);
      }
    }
  }
};

void labelTree(benchmark::State& state, const TreeModel& model) {
  state.SetLabel(std::string(kTreeModels[state.range(0)]) + " n=" + std::to_string(model.armCoordinates()));
}

// One call of the tree model per iteration, over the state pool: `Op` is evaluate (M,
// C xi_dot and G: what the closed-form BM_ModelEvaluate computes for the paper's vehicle)
// or forwardDynamics (xi_ddot from a generalized force: the plant's derivative).
enum class TreeOp { kEvaluate, kForwardDynamics };

template <TreeOp Op>
void BM_Tree(benchmark::State& state) {
  const TreeModel model(benchTree(static_cast<int>(state.range(0))));
  const TreeStatePool p(model.coordinates());
  TreeDynamics d;
  VecN acc;
  int k = 0;
  for (auto _ : state) {
    if constexpr (Op == TreeOp::kEvaluate) {
      model.evaluate(p.xi[k], p.xi_dot[k], d);
      benchmark::DoNotOptimize(d);
    } else {
      model.forwardDynamics(p.xi[k], p.xi_dot[k], p.force[k], acc);
      benchmark::DoNotOptimize(acc);
    }
    k = (k + 1) % TreeStatePool::kSize;
  }
  labelTree(state, model);
}
BENCHMARK(BM_Tree<TreeOp::kEvaluate>)->Name("BM_TreeEvaluate")->DenseRange(0, 4)->ArgNames({"model"});
BENCHMARK(BM_Tree<TreeOp::kForwardDynamics>)->Name("BM_TreeForwardDynamics")->DenseRange(0, 4)->ArgNames({"model"});

// One closed-loop step, Simulation::advance() with ANFTSMC+NDO and RK4 (the paper scenario
// on the tree's vehicle, every arm joint holding 0.5 rad), on the general path: what
// BM_Step times on the closed form. `implicit`: the law's implicit discretization, which
// the 7-joint arms need at dt = 1e-4 s (the explicit law diverges on them within 7 steps,
// docs/model.md). A run that diverges starts over untimed.
void BM_TreeStep(benchmark::State& state) {
  auto tree = std::make_shared<RigidBodyTree>(benchTree(static_cast<int>(state.range(0))));
  Scenario scenario;
  scenario.urdf = UrdfVehicle{kTreeModels[state.range(0)], "", tree, false};
  scenario.duration = std::numeric_limits<double>::infinity();
  scenario.controller.observer.bandwidth = 100.0;  // as models/*.json
  if (state.range(1) != 0) scenario.controller.discretization = control::Discretization::kImplicit;
  resizeDefaultsToVehicle(scenario);
  const std::optional<Simulation> sim = timeSteps(state, scenario);
  state.SetLabel(std::string(kTreeModels[state.range(0)]) + " n=" + std::to_string(sim->coordinates() - 6) +
                 (state.range(1) != 0 ? " implicit" : " explicit"));
}
BENCHMARK(BM_TreeStep)->ArgsProduct({{0, 1, 2, 3, 4}, {0, 1}})->ArgNames({"model", "implicit"});

// ------------------------------------------------------------- MuJoCo reference

#ifdef AMSIM_BENCH_MUJOCO
// The same vehicle as a MuJoCo model (tests/support builds the XML). MuJoCo rejects a
// moving body with a zero principal inertia, so the links get a tiny Iz as in the tests.
class MujocoVehicle {
 public:
  MujocoVehicle() {
    ModelParams params;
    params.links[0].inertia.z() = 1e-7;
    params.links[1].inertia.z() = 1e-9;
    char path[] = "/tmp/amsim-bench-mujoco-XXXXXX.xml";
    const int fd = mkstemps(path, 4);
    if (fd < 0) throw std::runtime_error("cannot create a temporary MuJoCo model file");
    close(fd);
    {
      std::ofstream out(path);
      out << test::MujocoOracle::xml(params);
    }
    char error[1000] = "";
    model = mj_loadXML(path, nullptr, error, sizeof error);
    std::remove(path);
    if (!model) throw std::runtime_error(error);
    model->opt.timestep = 1e-4;
    model->opt.integrator = mjINT_RK4;
    data = mj_makeData(model);
  }
  ~MujocoVehicle() {
    mj_deleteData(data);
    mj_deleteModel(model);
  }
  void setState(int k) {
    const StatePool& p = pool();
    for (int i = 0; i < kDof; ++i) {
      data->qpos[i] = p.xi[k][i];
      data->qvel[i] = p.xi_dot[k][i];
    }
  }
  mjModel* model;
  mjData* data;
};

// mj_step with RK4: four full forward passes (with MuJoCo's general pipeline).
void BM_MujocoStepRk4(benchmark::State& state) {
  MujocoVehicle v;
  int k = 0;
  for (auto _ : state) {
    v.setState(k);
    mj_step(v.model, v.data);
    benchmark::DoNotOptimize(v.data->qacc[0]);
    k = (k + 1) % StatePool::kSize;
  }
}
BENCHMARK(BM_MujocoStepRk4);

// M and the bias forces C xi_dot + G: position stage (kinematics, composite inertia,
// factorization) plus the velocity stage (recursive Newton-Euler).
void BM_MujocoInertiaAndBias(benchmark::State& state) {
  MujocoVehicle v;
  int k = 0;
  for (auto _ : state) {
    v.setState(k);
    mj_fwdPosition(v.model, v.data);
    mj_fwdVelocity(v.model, v.data);
    benchmark::DoNotOptimize(v.data->qfrc_bias[0]);
    benchmark::DoNotOptimize(v.data->qM[0]);
    k = (k + 1) % StatePool::kSize;
  }
}
BENCHMARK(BM_MujocoInertiaAndBias);

// The same two MuJoCo stages on the tree models (MJCF from tests/support/mujoco_oracle).
void BM_MujocoTreeInertiaAndBias(benchmark::State& state) {
  const RigidBodyTree tree = benchTree(static_cast<int>(state.range(0)));
  test::TreeMujocoOracle oracle(tree);
  const TreeStatePool p(oracle.coordinates());
  mjModel* m = oracle.model();
  mjData* d = oracle.data();
  int k = 0;
  for (auto _ : state) {
    oracle.setState(p.xi[k], p.xi_dot[k]);
    mj_fwdPosition(m, d);
    mj_fwdVelocity(m, d);
    benchmark::DoNotOptimize(d->qfrc_bias[0]);
    benchmark::DoNotOptimize(d->qM[0]);
    k = (k + 1) % TreeStatePool::kSize;
  }
  state.SetLabel(std::string(kTreeModels[state.range(0)]) + " n=" + std::to_string(oracle.coordinates() - 6));
}
BENCHMARK(BM_MujocoTreeInertiaAndBias)->DenseRange(0, 4)->ArgNames({"model"});

// mj_step with RK4 at dt = 1e-4 s on the tree models: the plant's four stages with
// MuJoCo's general pipeline (no controller), against BM_TreeStep's whole closed-loop step.
void BM_MujocoTreeStepRk4(benchmark::State& state) {
  const RigidBodyTree tree = benchTree(static_cast<int>(state.range(0)));
  test::TreeMujocoOracle oracle(tree);
  const TreeStatePool p(oracle.coordinates());
  mjModel* m = oracle.model();
  mjData* d = oracle.data();
  m->opt.integrator = mjINT_RK4;
  m->opt.timestep = 1e-4;
  int k = 0;
  for (auto _ : state) {
    oracle.setState(p.xi[k], p.xi_dot[k]);
    mj_step(m, d);
    benchmark::DoNotOptimize(d->qacc[0]);
    k = (k + 1) % TreeStatePool::kSize;
  }
  state.SetLabel(std::string(kTreeModels[state.range(0)]) + " n=" + std::to_string(oracle.coordinates() - 6));
}
BENCHMARK(BM_MujocoTreeStepRk4)->DenseRange(0, 4)->ArgNames({"model"});
#endif

}  // namespace
}  // namespace amsim::sim

BENCHMARK_MAIN();
