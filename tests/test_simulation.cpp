// The closed loop: determinism, queued commands and their replay, no heap use inside a
// step, divergence detection, zero-order hold, and the paper's ranking of the laws.
#include "sim/core/error.hpp"
#include "sim/runner.hpp"
#include "sim/simulation.hpp"

#include "support/allocation_counter.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <string>
#include <vector>

namespace amsim::sim {
namespace {

using test::AllocationCounter;

// ------------------------------------------------------------------- helpers

template <class T>
  requires std::is_arithmetic_v<T>
bool sameBytes(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}
// The coefficients only: a vector sized at run time has unused storage beyond them.
template <class Derived>
bool sameBytes(const Eigen::MatrixBase<Derived>& a, const Eigen::MatrixBase<Derived>& b) {
  return a.size() == b.size() &&
         std::memcmp(a.derived().data(), b.derived().data(), sizeof(double) * a.size()) == 0;
}

// Field by field (a whole-struct memcmp would also compare padding). Names the first
// field that differs, or returns an empty string.
std::string firstDifference(const Sample& a, const Sample& b) {
  if (!sameBytes(a.step, b.step)) return "step";
  if (!sameBytes(a.t, b.t)) return "t";
  if (!sameBytes(a.xi, b.xi)) return "xi";
  if (!sameBytes(a.xi_dot, b.xi_dot)) return "xi_dot";
  if (!sameBytes(a.xi_ref, b.xi_ref)) return "xi_ref";
  if (!sameBytes(a.e, b.e)) return "e";
  if (!sameBytes(a.u, b.u)) return "u";
  if (!sameBytes(a.f_hat, b.f_hat)) return "f_hat";
  if (!sameBytes(a.f, b.f)) return "f";
  if (!sameBytes(a.s, b.s)) return "s";
  if (!sameBytes(a.c_hat, b.c_hat)) return "c_hat";
  return "";
}

Scenario withController(control::ControllerType type, IntegratorType integrator, double duration) {
  Scenario s;
  s.controller.gains = control::defaultGains(type);
  s.controller.observer.enabled = type == control::ControllerType::kAnftsmc;
  s.integrator.type = integrator;
  s.duration = duration;
  return s;
}

std::string label(const Scenario& s) {
  return std::string(control::controllerName(s.controllerType())) +
         (s.integrator.type == IntegratorType::kRk4 ? "/rk4" : "/dopri5") +
         (s.controller.discretization == control::Discretization::kImplicit ? "/implicit" : "");
}

// Every law with each integrator, and each law's implicit discretization with RK4.
std::vector<Scenario> everyControllerAndIntegrator(double duration) {
  std::vector<Scenario> out;
  for (control::ControllerType c : {control::ControllerType::kAnftsmc, control::ControllerType::kNftsmc, control::ControllerType::kSmc}) {
    for (IntegratorType i : {IntegratorType::kRk4, IntegratorType::kDopri5})
      out.push_back(withController(c, i, duration));
    Scenario implicit = withController(c, IntegratorType::kRk4, duration);
    implicit.controller.discretization = control::Discretization::kImplicit;
    out.push_back(implicit);
  }
  return out;
}

// -------------------------------------------------------------- determinism

// Two simulations of one scenario advanced side by side (so any hidden shared state
// would show), compared bit for bit at every sample of the whole run.
void expectLockstepIdentical(const Scenario& scenario) {
  Simulation a(scenario), b(scenario);
  ASSERT_EQ(firstDifference(a.sample(), b.sample()), "") << label(scenario) << " at t = 0";
  const std::uint64_t total = scenario.totalSteps();
  while (a.steps() < total) {
    const bool ok_a = a.advance(), ok_b = b.advance();
    ASSERT_EQ(ok_a, ok_b) << label(scenario);
    ASSERT_EQ(firstDifference(a.sample(), b.sample()), "") << label(scenario) << " step " << a.steps();
    if (!ok_a) break;
  }
  EXPECT_EQ(a.steps(), b.steps());
  EXPECT_EQ(a.divergenceReason(), b.divergenceReason());
}

TEST(Simulation, ThePaperScenarioTwiceIsBitIdentical) {
  expectLockstepIdentical(Scenario{});
}

TEST(Simulation, EveryControllerAndIntegratorIsBitIdentical) {
  for (const Scenario& s : everyControllerAndIntegrator(0.5)) expectLockstepIdentical(s);
}

TEST(Simulation, RunScenarioTwiceGivesTheSameSamplesAndMetrics) {
  const Scenario scenario = withController(control::ControllerType::kAnftsmc, IntegratorType::kDopri5, 0.5);
  std::vector<Sample> first;
  const RunResult r1 = runScenario(scenario, {.on_sample = [&](const Sample& s) { first.push_back(s); }, .on_progress = {}});
  std::size_t k = 0;
  std::string difference;
  const RunResult r2 = runScenario(scenario, {.on_sample = [&](const Sample& s) {
                                                if (difference.empty() && k < first.size())
                                                  difference = firstDifference(first[k], s);
                                                ++k;
                                              },
                                              .on_progress = {}});
  EXPECT_EQ(difference, "");
  EXPECT_EQ(k, first.size());
  EXPECT_EQ(first.size(), scenario.totalSteps() + 1);
  EXPECT_EQ(r1.steps, r2.steps);
  for (int i = 0; i < kDof; ++i) {
    EXPECT_TRUE(sameBytes(r1.metrics.coordinates[i].rms, r2.metrics.coordinates[i].rms));
    EXPECT_TRUE(sameBytes(r1.metrics.inputs[i].chattering, r2.metrics.inputs[i].chattering));
  }
}

// --------------------------------------------------------------- commands

control::AnftsmcGains changedGains() {
  control::AnftsmcGains g;
  g.k = Vec8::Constant(80.0);
  g.alpha = Vec8::Constant(25.0);
  return g;
}

Disturbance changedDisturbance() {
  Disturbance d;
  d.count = 1;
  d.terms[0].kind = DisturbanceTerm::Kind::kConstant;
  d.terms[0].amplitude = Vec8::LinSpaced(-0.5, 0.5);
  return d;
}

// A queued command takes effect at the next sample: the plant's interval before it ran
// with the old values (same state as without the command), the sample after uses the new.
TEST(Simulation, QueuedGainsApplyAtTheNextSample) {
  const Scenario scenario = withController(control::ControllerType::kAnftsmc, IntegratorType::kRk4, 0.05);
  Simulation with(scenario), without(scenario);
  for (int k = 0; k < 100; ++k) with.advance(), without.advance();
  with.queueGains(control::AnftsmcGains{});          // superseded: a later call before advance() wins
  with.queueGains(changedGains());
  EXPECT_EQ(std::get<control::AnftsmcGains>(with.gains()).k, control::AnftsmcGains{}.k) << "applied too early";
  EXPECT_EQ(std::get<control::AnftsmcGains>(with.gainsAfterQueued()).k, changedGains().k);
  with.advance(), without.advance();
  EXPECT_TRUE(with.appliedGains());
  EXPECT_FALSE(without.appliedGains());
  EXPECT_EQ(std::get<control::AnftsmcGains>(with.gains()).k, changedGains().k);
  // Same state at sample 101 (the interval ran with u_100), different control from it on.
  EXPECT_TRUE(sameBytes(with.sample().xi, without.sample().xi));
  EXPECT_TRUE(sameBytes(with.sample().xi_dot, without.sample().xi_dot));
  EXPECT_FALSE(sameBytes(with.sample().u, without.sample().u));
  // s = e_dot + alpha e + beta phi(e): the new alpha is in it.
  const Vec8 ds = with.sample().s - without.sample().s;
  const Vec8 expected_ds = (changedGains().alpha - control::AnftsmcGains{}.alpha).cwiseProduct(with.sample().e);
  EXPECT_LT((ds - expected_ds).norm(), 1e-9 * (1 + expected_ds.norm()));
  with.advance();
  EXPECT_FALSE(with.appliedGains()) << "a command applies once";
}

TEST(Simulation, QueuedDisturbanceAppliesAtTheNextSample) {
  const Scenario scenario = withController(control::ControllerType::kSmc, IntegratorType::kRk4, 0.05);
  Simulation with(scenario), without(scenario);
  for (int k = 0; k < 50; ++k) with.advance(), without.advance();
  with.queueDisturbance(changedDisturbance());
  EXPECT_EQ(with.disturbanceAfterQueued().terms[0].kind, DisturbanceTerm::Kind::kConstant);
  with.advance(), without.advance();
  EXPECT_TRUE(with.appliedDisturbance());
  EXPECT_TRUE(sameBytes(with.sample().xi, without.sample().xi));
  EXPECT_TRUE(sameBytes(with.sample().f, changedDisturbance().at(with.time())));
  with.advance(), without.advance();
  EXPECT_FALSE(sameBytes(with.sample().xi_dot, without.sample().xi_dot))
      << "the new disturbance acts on the plant over the following interval";
}

// The disturbance memo (RK4's midpoint, the sample at the last stage's time) never hands
// out a value for another time: every sample's f is f(t) evaluated afresh.
TEST(Simulation, EverySamplesDisturbanceIsTheDisturbanceAtItsTime) {
  for (const IntegratorType integrator : {IntegratorType::kRk4, IntegratorType::kDopri5}) {
    const Scenario scenario = withController(control::ControllerType::kAnftsmc, integrator, 0.05);
    Simulation sim(scenario);
    for (int k = 0; k < 300; ++k) {
      ASSERT_TRUE(sim.advance());
      ASSERT_TRUE(sameBytes(sim.sample().f, scenario.disturbance.at(sim.time()))) << "step " << k;
    }
  }
}

struct Command {
  std::uint64_t at_step;
  std::optional<control::ControllerGains> gains;
  std::optional<Disturbance> disturbance;
};

std::vector<Sample> runWithLog(const Scenario& scenario, const std::vector<Command>& log) {
  Simulation sim(scenario);
  std::vector<Sample> samples{sim.sample()};
  std::size_t next = 0;
  while (sim.steps() < scenario.totalSteps()) {
    for (; next < log.size() && log[next].at_step == sim.steps(); ++next) {
      if (log[next].gains) sim.queueGains(*log[next].gains);
      if (log[next].disturbance) sim.queueDisturbance(*log[next].disturbance);
    }
    if (!sim.advance()) break;
    samples.push_back(sim.sample());
  }
  return samples;
}

TEST(Simulation, TheSameCommandLogReplaysBitIdentically) {
  for (IntegratorType integrator : {IntegratorType::kRk4, IntegratorType::kDopri5}) {
    const Scenario scenario = withController(control::ControllerType::kAnftsmc, integrator, 0.3);
    control::AnftsmcGains soft;
    soft.k = Vec8::Constant(30.0);
    soft.L1 = 0.01;
    const std::vector<Command> log = {
        {100, changedGains(), std::nullopt},
        {101, std::nullopt, changedDisturbance()},
        {1500, soft, paperDisturbance()},
        {2999, control::AnftsmcGains{}, std::nullopt},
    };
    const std::vector<Sample> first = runWithLog(scenario, log);
    const std::vector<Sample> replay = runWithLog(scenario, log);
    const std::vector<Sample> no_commands = runWithLog(scenario, {});
    ASSERT_EQ(first.size(), scenario.totalSteps() + 1);
    ASSERT_EQ(replay.size(), first.size());
    for (std::size_t k = 0; k < first.size(); ++k)
      ASSERT_EQ(firstDifference(first[k], replay[k]), "") << "sample " << k;
    // The commands did change the run (from sample 101 on, not before).
    EXPECT_EQ(firstDifference(first[100], no_commands[100]), "");
    EXPECT_NE(firstDifference(first[101], no_commands[101]), "");
  }
}

// ------------------------------------------------------------ no heap in a step

TEST(Simulation, AdvanceNeverAllocates) {
  {
    // The counter sees allocations (or this test would pass vacuously). The pointers go
    // through a volatile so that the compiler cannot elide the new/delete and malloc/free
    // pairs, which it may now that the replacements live in another translation unit.
    AllocationCounter counter;
    std::vector<double> v(100);
    static int* volatile p = nullptr;
    p = new int(3);
    delete p;
    static void* volatile m = nullptr;
    m = std::malloc(64);
    std::free(m);
    EXPECT_GE(counter.count(), 3);
    (void)v;
  }
  std::vector<Scenario> scenarios = everyControllerAndIntegrator(1.0);
  Scenario limited = withController(control::ControllerType::kAnftsmc, IntegratorType::kRk4, 1.0);
  limited.actuators.limits = Vec8::Constant(50.0);
  limited.actuators.rate_limits = Vec8::Constant(1e4);
  limited.actuators.time_constants = Vec8::Constant(0.01);
  scenarios.push_back(limited);  // the actuator stage adds no allocation either
  for (const Scenario& scenario : scenarios) {
    Simulation sim(scenario);
    long allocations = 0;
    bool ok = true;
    {
      AllocationCounter counter;
      for (int k = 0; k < 500 && ok; ++k) ok = sim.advance();
      allocations = counter.count();
    }
    EXPECT_TRUE(ok) << label(scenario) << ": " << sim.divergenceReason();
    EXPECT_EQ(allocations, 0) << label(scenario) << " over 500 steps";

    // Applying queued commands inside a step does not allocate either.
    const control::ControllerGains gains = sim.gains();
    const Disturbance disturbance = changedDisturbance();
    bool applied = false;
    {
      AllocationCounter counter;
      sim.queueGains(gains);
      sim.queueDisturbance(disturbance);
      ok = sim.advance();
      applied = sim.appliedGains() && sim.appliedDisturbance();
      allocations = counter.count();
    }
    EXPECT_TRUE(ok) << label(scenario) << ": " << sim.divergenceReason();
    EXPECT_TRUE(applied) << label(scenario);
    EXPECT_EQ(allocations, 0) << label(scenario) << " applying commands";
  }
}

// ---------------------------------------------------------------- divergence

TEST(Simulation, ThePrintedGainsDivergeEarlyWithAClearMessage) {
  Scenario scenario;  // the paper scenario, dt = 1e-4, RK4
  control::AnftsmcGains printed;
  printed.a = Vec8::Constant(15.0);
  printed.b = Vec8::Constant(5.0);
  scenario.controller.gains = printed;
  const RunResult result = runScenario(scenario);
  ASSERT_EQ(result.status, RunStatus::kDiverged) << "t_end " << result.t_end;
  EXPECT_LT(result.t_end, 0.1);
  EXPECT_LT(result.steps, scenario.totalSteps());
  bool names_a_coordinate = false;
  for (std::string_view name : kCoordinateNames)
    names_a_coordinate |= result.message.find(" of " + std::string(name) + " ") != std::string::npos;
  EXPECT_TRUE(names_a_coordinate) << result.message;
  EXPECT_NE(result.message.find("smaller dt"), std::string::npos) << result.message;
  // The metrics cover the samples before the diverging one (whose values are absurd).
  EXPECT_EQ(result.metrics.samples, result.steps);
  EXPECT_TRUE(std::isfinite(result.metrics.coordinates[2].rms));
}

TEST(Simulation, ADivergedSimulationStaysStopped) {
  Scenario scenario;
  control::AnftsmcGains printed;
  printed.a = Vec8::Constant(15.0);
  printed.b = Vec8::Constant(5.0);
  scenario.controller.gains = printed;
  Simulation sim(scenario);
  while (sim.advance()) ASSERT_LT(sim.steps(), scenario.totalSteps());
  ASSERT_TRUE(sim.diverged());
  const std::uint64_t steps = sim.steps();
  const std::string reason = sim.divergenceReason();
  EXPECT_FALSE(sim.advance());
  EXPECT_EQ(sim.steps(), steps);
  EXPECT_EQ(sim.divergenceReason(), reason);
  EXPECT_FALSE(reason.empty());
}

TEST(Simulation, ANonFiniteInitialStateIsRejected) {
  Scenario scenario;
  scenario.xi0[4] = std::numeric_limits<double>::quiet_NaN();
  try {
    Simulation sim(scenario);
    ADD_FAILURE() << "a NaN initial theta was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.path(), "initial.xi.theta");
    EXPECT_NE(std::string(e.what()).find("finite"), std::string::npos) << e.what();
  }
  scenario = Scenario{};
  scenario.xi_dot0[7] = std::numeric_limits<double>::infinity();
  try {
    runScenario(scenario);
    ADD_FAILURE() << "an infinite initial q2 rate was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.path(), "initial.xi_dot.q2");
  }
}

// ------------------------------------------------------------- zero-order hold

TEST(Simulation, TheControlIsHeldBetweenControllerSamples) {
  // The paper's loop needs a control every 1e-4 s; integrate 5 times finer under it.
  Scenario scenario = withController(control::ControllerType::kAnftsmc, IntegratorType::kRk4, 0.02);
  scenario.dt = 2e-5;
  scenario.controller.sample_period = 5 * scenario.dt;
  ASSERT_EQ(scenario.stepsPerControl(), 5);
  std::vector<Sample> samples;
  const RunResult result = runScenario(scenario, {.on_sample = [&](const Sample& s) { samples.push_back(s); }, .on_progress = {}});
  ASSERT_EQ(result.status, RunStatus::kFinished) << result.message;
  ASSERT_EQ(samples.size(), 1001u);
  int changes = 0;
  for (std::size_t k = 1; k < samples.size(); ++k) {
    const Sample& held = samples[k - k % 5];
    if (k % 5 != 0) {
      EXPECT_TRUE(sameBytes(samples[k].u, held.u)) << "sample " << k;
      EXPECT_TRUE(sameBytes(samples[k].f_hat, held.f_hat)) << "sample " << k;
      EXPECT_TRUE(sameBytes(samples[k].s, held.s)) << "sample " << k;
      EXPECT_TRUE(sameBytes(samples[k].c_hat, held.c_hat)) << "sample " << k;
      // The state keeps moving under the held control.
      EXPECT_FALSE(sameBytes(samples[k].xi_dot, samples[k - 1].xi_dot)) << "sample " << k;
    } else {
      changes += !sameBytes(samples[k].u, samples[k - 5].u);
    }
  }
  EXPECT_EQ(changes, 200) << "a new control at every fifth sample";

  Scenario every_step = scenario;
  every_step.controller.sample_period = 0.0;
  Simulation sim(every_step);
  const VecN u0 = sim.sample().u;
  sim.advance();
  EXPECT_FALSE(sameBytes(sim.sample().u, u0)) << "sample_period 0 controls every step";
}

// ----------------------------------------------------------------- the paper

TEST(Simulation, ThePaperScenarioReproducesTheRanking) {
  const Scenario paper;
  ASSERT_EQ(paper.duration, 10.0);
  ASSERT_EQ(paper.dt, 1e-4);
  ASSERT_EQ(paper.integrator.type, IntegratorType::kRk4);
  ASSERT_EQ(paper.controllerType(), control::ControllerType::kAnftsmc);
  ASSERT_TRUE(paper.controller.observer.enabled);
  ASSERT_EQ(paper.totalSteps(), 100000u);

  // The paper's baselines have no observer.
  Scenario nftsmc = paper, smc = paper;
  nftsmc.controller.gains = control::NftsmcGains{};
  nftsmc.controller.observer.enabled = false;
  smc.controller.gains = control::SmcGains{};
  smc.controller.observer.enabled = false;

  const RunResult a = runScenario(paper), n = runScenario(nftsmc), s = runScenario(smc);
  ASSERT_EQ(a.status, RunStatus::kFinished) << a.message;
  EXPECT_EQ(a.steps, 100000u);
  auto rms = [](const RunResult& r, int i) { return r.metrics.coordinates[i].rms; };
  constexpr int kX = 0, kY = 1, kZ = 2, kPsi = 5, kQ2 = 7;
  EXPECT_LT(rms(a, kQ2), rms(n, kQ2)) << "q2: ANFTSMC+NDO against NFTSMC";
  EXPECT_LT(rms(a, kQ2), rms(s, kQ2)) << "q2: ANFTSMC+NDO against SMC";
  for (int i : {kX, kY, kZ, kPsi})
    EXPECT_LT(rms(a, i), rms(s, i)) << kCoordinateNames[i] << ": ANFTSMC+NDO against SMC";
}


// ---------------------------------------------------------------- external control

// An external law fed from controlRequest() by the same law in the test gives the built-in
// law's samples bit for bit (s and c_hat, the law's internals, are not carried), with and
// without the observer on top; and its steps allocate nothing either.
TEST(Simulation, AnExternalLawGetsTheBuiltInLawsInputsAndGivesItsSamples) {
  for (control::ControllerType type : {control::ControllerType::kSmc, control::ControllerType::kAnftsmc}) {
    Scenario builtin = withController(type, IntegratorType::kRk4, 0.2);
    Scenario external = builtin;
    external.controller.gains = control::Anftsmc::Gains{};
    external.controller.external.emplace();
    Simulation a(builtin), b(external);
    control::Controller law(builtin.controller.gains);
    long allocations = 0;
    std::uint64_t instants = 0;
    auto serve = [&] {
      if (!b.awaitingControl()) return;
      ++instants;
      ASSERT_EQ(b.controlRequest().xi, b.sample().xi);
      const control::ControlOutput out = law.update(b.controlRequest(), b.controlPeriod());
      ASSERT_TRUE(b.applyControl(out.tau));
    };
    serve();
    while (a.steps() < builtin.totalSteps()) {
      AllocationCounter counter;
      ASSERT_TRUE(a.advance()) << a.divergenceReason();
      ASSERT_TRUE(b.advance());
      serve();
      allocations += counter.count();
      Sample sa = a.sample(), sb = b.sample();
      sa.s = sb.s;
      sa.c_hat = sb.c_hat;
      ASSERT_EQ(firstDifference(sa, sb), "") << control::controllerName(type) << " step " << a.steps();
    }
    EXPECT_EQ(instants, builtin.totalSteps() + 1);
    EXPECT_EQ(allocations, 0);
  }
}

TEST(Simulation, AnExternalScenarioIsRefusedByTheBatchRunner) {
  Scenario s;
  s.duration = 0.01;
  s.controller.external.emplace();
  try {
    runScenario(s);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), "external_needs_server");
  }
}

}  // namespace
}  // namespace amsim::sim
