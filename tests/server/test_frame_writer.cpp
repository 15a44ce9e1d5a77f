// The hand-written telemetry frame reads back as exactly io::sampleToJson's object (plus
// "session" and "wall"), value for value, including non-finite numbers as null.
#include "server/engine/frame_writer.hpp"
#include "server/io/result_json.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace amsim {
namespace {

sim::Sample randomSample(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-300, 300);
  auto value = [&] { return u(rng) * std::pow(10.0, exponent(rng) / 10); };
  sim::Sample s;
  s.step = rng() % 100000000;
  s.t = static_cast<double>(s.step) * 1e-4;
  for (int i = 0; i < kDof; ++i) {
    s.xi[i] = value();
    s.xi_dot[i] = value();
    s.xi_ref[i] = value();
    s.e[i] = s.xi[i] - s.xi_ref[i];
    s.u[i] = value();
    s.f_hat[i] = value();
    s.f[i] = value();
    s.s[i] = value();
  }
  for (int i = 0; i < 3; ++i) s.c_hat[i] = value();
  return s;
}

TEST(FrameWriter, ReadsBackAsSampleToJson) {
  std::mt19937_64 rng(42);
  for (int n = 0; n < 2000; ++n) {
    const sim::Sample s = randomSample(rng);
    std::string text;
    engine::writeSampleFrame(text, s, "abc123-7", 1797280381.125);
    const auto parsed = nlohmann::json::parse(text);
    auto expected = io::sampleToJson(s);
    expected["session"] = "abc123-7";
    expected["wall"] = 1797280381.125;
    ASSERT_EQ(parsed, expected) << text;
  }
}

TEST(FrameWriter, NonFiniteNumbersBecomeNull) {
  sim::Sample s;
  s.xi[2] = std::numeric_limits<double>::quiet_NaN();
  s.u[0] = std::numeric_limits<double>::infinity();
  std::string text;
  engine::writeSampleFrame(text, s, "x-1", 0.0);
  const auto parsed = nlohmann::json::parse(text);
  EXPECT_TRUE(parsed["xi"][2].is_null());
  EXPECT_TRUE(parsed["u"][0].is_null());
  EXPECT_EQ(parsed["xi"][1], 0.0);
}

// "-0" would read back as the integer 0 in nlohmann::json (and Python): -0.0 keeps its sign.
TEST(FrameWriter, NegativeZeroKeepsItsSign) {
  sim::Sample s;
  s.xi[4] = -0.0;
  std::string text;
  engine::writeSampleFrame(text, s, "x-1", 0.0);
  const auto parsed = nlohmann::json::parse(text);
  EXPECT_TRUE(std::signbit(parsed["xi"][4].get<double>())) << text;
  EXPECT_FALSE(std::signbit(parsed["xi"][3].get<double>()));
}

}  // namespace
}  // namespace amsim
