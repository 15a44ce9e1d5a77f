// The actuator stage between the law and the plant: the lag is the exact first-order
// response, the rate limit and the saturation hold exactly on every sample of a closed
// loop, saturated instants are counted, and no limits leave the loop untouched.
#include "sim/actuators.hpp"
#include "sim/core/error.hpp"
#include "sim/runner.hpp"
#include "sim/simulation.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace amsim::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(Actuators, DefaultSettingsAreInactive) {
  EXPECT_FALSE(ActuatorSettings{}.active());
  ActuatorSettings lag;
  lag.time_constants[7] = 0.01;
  EXPECT_TRUE(lag.active());
  ActuatorSettings limit;
  limit.limits[0] = 10.0;
  EXPECT_TRUE(limit.active());
}

TEST(Actuators, SaturationClipsToTheLimitExactly) {
  ActuatorSettings a;
  a.limits = Vec8::Constant(2.5);
  a.limits[7] = kInf;  // no limit on this input
  Actuators act(a);
  Vec8 c;
  c << 1.0, -1.0, 3.0, -3.0, 2.5, -2.5, 1e9, 1e9;
  const Vec8 y = act.apply(c, 1e-3);
  Vec8 expected;
  expected << 1.0, -1.0, 2.5, -2.5, 2.5, -2.5, 2.5, 1e9;
  for (int i = 0; i < kDof; ++i) EXPECT_EQ(y[i], expected[i]) << i;
}

TEST(Actuators, RateLimitBoundsEveryStepExactly) {
  ActuatorSettings a;
  a.rate_limits = Vec8::Constant(100.0);  // per second
  Actuators act(a);
  const double Ts = 1e-3;
  Vec8 command = Vec8::Constant(1.0);
  command[1] = -1.0;
  command[2] = 0.05;  // reachable in one step
  Vec8 previous = Vec8::Zero();
  for (int k = 1; k <= 20; ++k) {
    const Vec8 y = act.apply(command, Ts);
    for (int i = 0; i < kDof; ++i) EXPECT_LE(std::abs(y[i] - previous[i]), 100.0 * Ts) << "input " << i << " step " << k;
    previous = y;
    if (k == 1) {
      EXPECT_EQ(y[0], 0.1);
      EXPECT_EQ(y[1], -0.1);
      EXPECT_EQ(y[2], 0.05);
    }
  }
  EXPECT_EQ(previous[0], 1.0);  // reached after ten steps, then held
  EXPECT_EQ(previous[1], -1.0);
}

TEST(Actuators, LagIsTheExactFirstOrderResponse) {
  ActuatorSettings a;
  a.time_constants = Vec8::Constant(0.02);
  a.time_constants[3] = 0.0;  // no lag: the command passes unchanged
  Actuators act(a);
  const double Ts = 1e-3;
  const Vec8 command = Vec8::Constant(4.0);
  for (int k = 1; k <= 100; ++k) {
    const Vec8 y = act.apply(command, Ts);
    const double exact = 4.0 * (1.0 - std::exp(-k * Ts / 0.02));  // y(t_k) for a step at 0
    EXPECT_NEAR(y[0], exact, 1e-13) << "step " << k;
    EXPECT_EQ(y[3], 4.0);
  }
  act.reset();
  EXPECT_EQ(act.output(), Vec8::Zero());
}

TEST(Actuators, LagThenRateLimitThenSaturation) {
  ActuatorSettings a;
  a.time_constants = Vec8::Constant(0.01);
  a.rate_limits = Vec8::Constant(50.0);
  a.limits = Vec8::Constant(0.3);
  Actuators act(a);
  const double Ts = 1e-3;
  double y = 0.0;
  for (int k = 0; k < 200; ++k) {
    const double lagged = y + (1.0 - std::exp(-Ts / 0.01)) * (10.0 - y);
    double limited = y + std::clamp(lagged - y, -50.0 * Ts, 50.0 * Ts);
    while (std::abs(limited - y) > 50.0 * Ts) limited = std::nextafter(limited, y);  // the bound, exactly
    y = std::clamp(limited, -0.3, 0.3);
    EXPECT_EQ(act.apply(Vec8::Constant(10.0), Ts)[5], y) << "step " << k;
  }
  EXPECT_EQ(y, 0.3);
}

// The paper scenario with limits that bind: every applied input respects them.
Scenario limitedPaper(double duration) {
  Scenario s;
  s.duration = duration;
  s.actuators.limits << 40, 40, 60, 2, 2, 1, 1.5, 1.5;
  s.actuators.rate_limits = Vec8::Constant(2000.0);
  s.actuators.time_constants = Vec8::Constant(0.01);
  return s;
}

TEST(Actuators, EveryAppliedInputRespectsTheLimitsInTheClosedLoop) {
  const Scenario s = limitedPaper(0.2);
  const double Ts = s.dt;
  Vec8 previous = Vec8::Zero();
  Vec8 saturated = Vec8::Zero();
  std::uint64_t samples = 0;
  bool first = true;
  RunCallbacks callbacks;
  callbacks.on_sample = [&](const Sample& sample) {
    for (int i = 0; i < kDof; ++i) {
      EXPECT_LE(std::abs(sample.u[i]), s.actuators.limits[i]) << "input " << i << " at t = " << sample.t;
      EXPECT_LE(std::abs(sample.u[i] - previous[i]), s.actuators.rate_limits[i] * Ts)
          << "input " << i << " at t = " << sample.t;
      if (std::abs(sample.u[i]) == s.actuators.limits[i]) saturated[i] += 1;
    }
    if (first) {  // the first output is one lag step from zero, not the raw command
      EXPECT_LE(sample.u.cwiseAbs().maxCoeff(), s.actuators.rate_limits[0] * Ts);
      first = false;
    }
    previous = sample.u;
    ++samples;
  };
  const RunResult r = runScenario(s, callbacks);
  ASSERT_EQ(r.status, RunStatus::kFinished) << r.message;
  for (int i = 0; i < kDof; ++i)
    EXPECT_EQ(r.metrics.inputs[i].saturated_fraction, saturated[i] / static_cast<double>(samples)) << i;
  EXPECT_GT(r.metrics.inputs[2].saturated_fraction, 0.0);  // the 6 m climb saturates the thrust
}

TEST(Actuators, NoLimitsMeansZeroSaturationAndTheSameSamples) {
  Scenario plain;
  plain.duration = 0.05;
  Scenario unreachable = plain;  // limits no input reaches: the stage runs but changes nothing
  unreachable.actuators.limits = Vec8::Constant(1e300);
  ASSERT_TRUE(unreachable.actuators.active());
  Simulation a(plain), b(unreachable);
  for (int k = 0; k < 500; ++k) {
    ASSERT_TRUE(a.advance());
    ASSERT_TRUE(b.advance());
    ASSERT_EQ(std::memcmp(a.sample().u.data(), b.sample().u.data(), sizeof(double) * kDof), 0) << "step " << k;
    ASSERT_EQ(std::memcmp(a.sample().xi.data(), b.sample().xi.data(), sizeof(double) * kDof), 0) << "step " << k;
  }
  const RunResult r = runScenario(plain);
  for (int i = 0; i < kDof; ++i) EXPECT_EQ(r.metrics.inputs[i].saturated_fraction, 0.0);
}

TEST(Actuators, ALimitedRunIsBitIdenticalTwice) {
  const Scenario s = limitedPaper(0.05);
  Simulation a(s), b(s);
  for (int k = 0; k < 500; ++k) {
    ASSERT_TRUE(a.advance());
    ASSERT_TRUE(b.advance());
    ASSERT_EQ(std::memcmp(a.sample().u.data(), b.sample().u.data(), sizeof(double) * kDof), 0) << "step " << k;
  }
}

TEST(Actuators, InvalidSettingsNameTheInput) {
  Scenario s;
  s.actuators.limits[6] = -1.0;
  try {
    validateScenario(s);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.path(), "actuators.limits.q1");
  }
  s = Scenario{};
  s.actuators.time_constants[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(validateScenario(s), Error);
}

}  // namespace
}  // namespace amsim::sim
