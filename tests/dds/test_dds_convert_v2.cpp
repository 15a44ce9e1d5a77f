// The version 2 DDS converters (server/dds/convert.hpp) and vehicle descriptions
// (server/dds/vehicle.hpp) in process: a 20-coordinate sample (the most a v2 type holds; the
// server cannot run such a vehicle end to end yet) and today's 8-coordinate sim::Sample fill
// the bounded sequences at their own size with the same doubles, bit for bit, through a CDR
// round trip too; a reused sample allocates nothing; bad vehicle descriptions are rejected
// naming the field.
#include "server/dds/convert.hpp"
#include "server/dds/dds_bridge.hpp"
#include "server/dds/vehicle.hpp"
#include "sim/core/error.hpp"
#include "support/allocation_counter.hpp"

#include "amsim_idl/amsim.h"
#include "amsim_idl/amsim_ros2_v2.h"
#include "amsim_idl/amsim_v2.h"
#include "amsim_idl/amsim_v2PubSubTypes.h"

#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

namespace {

using amsim::dds::VehicleDescription;

// The shape sim::Sample takes with n-coordinate vehicles: vectors sized 6 + n at run time,
// at most 20, stored inline.
using VecN = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 20, 1>;
using MatN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 20, 20>;
struct SampleN {
  std::uint64_t step = 0;
  double t = 0.0;
  VecN xi, xi_dot, xi_ref, e, u, f_hat, f, s;
  amsim::Vec3 c_hat = amsim::Vec3::Zero();
};
struct ControlInputN {
  VecN xi, xi_dot;
  struct { VecN pos, vel, acc; } ref;
  struct { MatN M; VecN C_xidot, G; } nominal;
};

// Values that differ per field and coordinate and are not round decimals (a swapped or
// shifted element cannot go unnoticed), negative zero and a subnormal among them.
double value(int field, int i) {
  if (field == 0 && i == 1) return -0.0;
  if (field == 1 && i == 2) return 4.9406564584124654e-324;
  return std::sin(0.7 * field + 1.37 * i) * std::pow(10.0, (i % 5) - 2) + field;
}

template <class Vec>
void fill(Vec& v, int n, int field) {
  v.resize(n);  // a no-op on a fixed 8-vector when n = 8
  for (int i = 0; i < n; ++i) v[i] = value(field, i);
}

SampleN sampleN(int n) {
  SampleN s;
  s.step = 4242;
  s.t = 0.4242;
  VecN* fields[] = {&s.xi, &s.xi_dot, &s.xi_ref, &s.e, &s.u, &s.f_hat, &s.f, &s.s};
  for (int k = 0; k < 8; ++k) fill(*fields[k], n, k);
  s.c_hat = amsim::Vec3(1.0 / 3.0, -2.5, 1e-300);
  return s;
}

amsim::sim::Sample sample8() {
  amsim::sim::Sample s;
  s.step = 17;
  s.t = 0.0017;
  fill(s.xi, 8, 0);
  fill(s.xi_dot, 8, 1);
  fill(s.xi_ref, 8, 2);
  fill(s.e, 8, 3);
  fill(s.u, 8, 4);
  fill(s.f_hat, 8, 5);
  fill(s.f, 8, 6);
  fill(s.s, 8, 7);
  s.c_hat = amsim::Vec3(1.0 / 3.0, -2.5, 1e-300);
  return s;
}

// Bit for bit (so -0.0 differs from 0.0, and a NaN would equal itself).
template <class Vec>
void expectSameBits(const std::vector<double>& got, const Vec& want, const char* what) {
  ASSERT_EQ(got.size(), static_cast<std::size_t>(want.size())) << what;
  for (std::size_t i = 0; i < got.size(); ++i) {
    const double w = want[static_cast<Eigen::Index>(i)];
    EXPECT_EQ(std::memcmp(&got[i], &w, sizeof w), 0) << what << "[" << i << "]: " << got[i] << " vs " << w;
  }
}

void expectSameBits(const std::vector<double>& got, const std::array<double, 8>& want, const char* what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  EXPECT_EQ(std::memcmp(got.data(), want.data(), sizeof want), 0) << what;
}

template <class State, class SampleT>
void expectState(const State& out, const SampleT& s) {
  EXPECT_EQ(out.seq(), 99u);
  EXPECT_EQ(out.t(), s.t);
  expectSameBits(out.xi(), s.xi, "xi");
  expectSameBits(out.xi_dot(), s.xi_dot, "xi_dot");
  expectSameBits(out.xi_ref(), s.xi_ref, "xi_ref");
  expectSameBits(out.e(), s.e, "e");
}

template <class Torque, class SampleT>
void expectTorque(const Torque& out, const SampleT& s) {
  expectSameBits(out.u(), s.u, "u");
  expectSameBits(out.f_hat(), s.f_hat, "f_hat");
  expectSameBits(out.f(), s.f, "f");
  expectSameBits(out.s(), s.s, "s");
  for (int i = 0; i < 3; ++i) EXPECT_EQ(out.c_hat()[static_cast<std::size_t>(i)], s.c_hat[i]);
}

TEST(DdsConvertV2, TwentyCoordinatesFillEverySequenceAtItsSize) {
  const SampleN s = sampleN(20);
  amsim::v2::StateSample state;
  amsim::v2::TorqueSample torque;
  amsim::dds::fillStateV2(state, "session-20", 99, s);
  amsim::dds::fillTorqueV2(torque, "session-20", 99, s);
  EXPECT_EQ(state.session_id(), "session-20");
  expectState(state, s);
  expectTorque(torque, s);
  EXPECT_EQ(torque.seq(), 99u);
  EXPECT_EQ(torque.t(), s.t);
  // The ROS 2 mirror types take the same converters.
  amsim::msg::dds_::StateSampleV2_ ros2_state;
  amsim::msg::dds_::TorqueSampleV2_ ros2_torque;
  amsim::dds::fillStateV2(ros2_state, "session-20", 99, s);
  amsim::dds::fillTorqueV2(ros2_torque, "session-20", 99, s);
  expectState(ros2_state, s);
  expectTorque(ros2_torque, s);
  EXPECT_FALSE(amsim::dds::fitsV1(s));
}

TEST(DdsConvertV2, AShorterSampleAfterALongerOneShrinksTheSequences) {
  amsim::v2::StateSample state;
  amsim::dds::fillStateV2(state, "a", 99, sampleN(20));
  const SampleN seven = sampleN(7);
  amsim::dds::fillStateV2(state, "a", 99, seven);
  expectState(state, seven);
}

TEST(DdsConvertV2, EightCoordinatesMatchTheV1ArraysBitForBit) {
  const amsim::sim::Sample s = sample8();
  ASSERT_TRUE(amsim::dds::fitsV1(s));
  amsim::StateSample v1_state;
  amsim::TorqueSample v1_torque;
  amsim::dds::fillState(v1_state, "paper", 99, s);
  amsim::dds::fillTorque(v1_torque, "paper", 99, s);
  amsim::v2::StateSample state;
  amsim::v2::TorqueSample torque;
  amsim::dds::fillStateV2(state, "paper", 99, s);
  amsim::dds::fillTorqueV2(torque, "paper", 99, s);
  expectSameBits(state.xi(), v1_state.xi(), "xi");
  expectSameBits(state.xi_dot(), v1_state.xi_dot(), "xi_dot");
  expectSameBits(state.xi_ref(), v1_state.xi_ref(), "xi_ref");
  expectSameBits(state.e(), v1_state.e(), "e");
  expectSameBits(torque.u(), v1_torque.u(), "u");
  expectSameBits(torque.f_hat(), v1_torque.f_hat(), "f_hat");
  expectSameBits(torque.f(), v1_torque.f(), "f");
  expectSameBits(torque.s(), v1_torque.s(), "s");
  EXPECT_EQ(torque.c_hat(), v1_torque.c_hat());
  EXPECT_EQ(state.t(), v1_state.t());
  EXPECT_EQ(state.seq(), v1_state.seq());
}

TEST(DdsConvertV2, TwentyCoordinatesSurviveACdrRoundTrip) {
  const SampleN s = sampleN(20);
  amsim::v2::StateSample state;
  amsim::dds::fillStateV2(state, "round-trip", 99, s);
  amsim::v2::StateSamplePubSubType type;
  // The type's maximum size holds a full sample: the bounds in the IDL are the converters'.
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.m_typeSize);
  ASSERT_TRUE(type.serialize(&state, &payload));
  amsim::v2::StateSample back;
  ASSERT_TRUE(type.deserialize(&payload, &back));
  EXPECT_EQ(back.session_id(), "round-trip");
  expectState(back, s);
}

TEST(DdsConvertV2, ControlRequestOfTwentyCoordinatesHasARowMajorM0) {
  ControlInputN in;
  fill(in.xi, 20, 0);
  fill(in.xi_dot, 20, 1);
  fill(in.ref.pos, 20, 2);
  fill(in.ref.vel, 20, 3);
  fill(in.ref.acc, 20, 4);
  fill(in.nominal.C_xidot, 20, 5);
  fill(in.nominal.G, 20, 6);
  in.nominal.M.resize(20, 20);
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) in.nominal.M(i, j) = 100.0 * i + j + 0.125;
  amsim::v2::ControlRequest r;
  amsim::dds::fillControlRequestV2(r, "ext", 5, 0.005, 0.001, in);
  EXPECT_EQ(r.seq(), 5u);
  EXPECT_EQ(r.t(), 0.005);
  EXPECT_EQ(r.Ts(), 0.001);
  expectSameBits(r.xi(), in.xi, "xi");
  expectSameBits(r.xi_dot(), in.xi_dot, "xi_dot");
  expectSameBits(r.xi_ref(), in.ref.pos, "xi_ref");
  expectSameBits(r.xi_ref_dot(), in.ref.vel, "xi_ref_dot");
  expectSameBits(r.xi_ref_ddot(), in.ref.acc, "xi_ref_ddot");
  expectSameBits(r.e(), VecN(in.xi - in.ref.pos), "e");
  expectSameBits(r.e_dot(), VecN(in.xi_dot - in.ref.vel), "e_dot");
  expectSameBits(r.C0_xidot(), in.nominal.C_xidot, "C0_xidot");
  expectSameBits(r.G0(), in.nominal.G, "G0");
  ASSERT_EQ(r.M0().size(), 400u);
  EXPECT_EQ(r.M0()[20 * 3 + 7], 307.125);   // row 3, column 7
  EXPECT_EQ(r.M0()[20 * 19 + 0], 1900.125);
}

TEST(DdsConvertV2, ControlRequestOfEightCoordinatesMatchesV1) {
  amsim::control::ControlInput in;
  fill(in.xi, 8, 0);
  fill(in.xi_dot, 8, 1);
  fill(in.ref.pos, 8, 2);
  fill(in.ref.vel, 8, 3);
  fill(in.ref.acc, 8, 4);
  fill(in.nominal.C_xidot, 8, 5);
  fill(in.nominal.G, 8, 6);
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) in.nominal.M(i, j) = 10.0 * i + j + 0.5;
  amsim::ControlRequest v1;
  amsim::v2::ControlRequest v2;
  amsim::dds::fillControlRequest(v1, "ext", 5, 0.005, 0.001, in);
  amsim::dds::fillControlRequestV2(v2, "ext", 5, 0.005, 0.001, in);
  expectSameBits(v2.xi(), v1.xi(), "xi");
  expectSameBits(v2.e(), v1.e(), "e");
  expectSameBits(v2.e_dot(), v1.e_dot(), "e_dot");
  expectSameBits(v2.G0(), v1.G0(), "G0");
  ASSERT_EQ(v2.M0().size(), 64u);
  EXPECT_EQ(std::memcmp(v2.M0().data(), v1.M0().data(), sizeof(double) * 64), 0);
}

TEST(DdsConvertV2, AReservedSampleIsFilledWithoutAllocating) {
  const SampleN s20 = sampleN(20);
  const SampleN s9 = sampleN(9);
  const amsim::sim::Sample s8 = sample8();
  // Longer than the small-string buffer: its capacity must be reused too.
  const std::string id = "a-session-id-longer-than-fifteen-characters";
  amsim::v2::StateSample state;
  amsim::v2::TorqueSample torque;
  amsim::dds::reserveStateV2(state);
  amsim::dds::reserveTorqueV2(torque);
  // The session id's buffer, once per reused sample (as the bridge's writer thread does).
  amsim::dds::fillStateV2(state, id, 0, s8);
  amsim::dds::fillTorqueV2(torque, id, 0, s8);
  amsim::test::AllocationCounter counter;
  for (std::uint64_t k = 0; k < 1000; ++k) {
    amsim::dds::fillStateV2(state, id, k, s20);
    amsim::dds::fillTorqueV2(torque, id, k, s20);
    amsim::dds::fillStateV2(state, id, k, s9);
    amsim::dds::fillTorqueV2(torque, id, k, s9);
    amsim::dds::fillStateV2(state, id, k, s8);
    amsim::dds::fillTorqueV2(torque, id, k, s8);
  }
  EXPECT_EQ(counter.count(), 0);
}

TEST(DdsVehicle, GuessedFromTheSampleSize) {
  const VehicleDescription paper = amsim::dds::guessVehicleFromSampleSize(8);
  EXPECT_EQ(paper.names, (std::vector<std::string>{"x", "y", "z", "phi", "theta", "psi", "q1", "q2"}));
  EXPECT_EQ(paper.units, (std::vector<std::string>{"m", "m", "m", "rad", "rad", "rad", "rad", "rad"}));
  const VehicleDescription widest = amsim::dds::guessVehicleFromSampleSize(20);
  ASSERT_EQ(widest.names.size(), 20u);
  EXPECT_EQ(widest.names.back(), "q14");
  EXPECT_EQ(amsim::dds::guessVehicleFromSampleSize(6).names.size(), 6u);
  EXPECT_NO_THROW(amsim::dds::validateVehicle(widest));
  for (std::size_t bad : {0u, 5u, 21u}) {
    try {
      amsim::dds::guessVehicleFromSampleSize(bad);
      ADD_FAILURE() << bad << " coordinates were accepted";
    } catch (const amsim::Error& e) {
      EXPECT_EQ(e.path(), "coordinates");
    }
  }
}

// The path of the error validateVehicle throws, "" when it accepts.
std::string rejectedAt(const VehicleDescription& v) {
  try {
    amsim::dds::validateVehicle(v);
  } catch (const amsim::Error& e) {
    EXPECT_EQ(e.kind(), amsim::ErrorKind::kInvalidInput);
    return e.path();
  }
  return "";
}

TEST(DdsVehicle, ABadDescriptionIsRejectedNamingTheField) {
  const VehicleDescription good = amsim::dds::guessVehicleFromSampleSize(8);
  EXPECT_EQ(rejectedAt(good), "");
  VehicleDescription v = good;
  v.units[7] = "deg";
  EXPECT_EQ(rejectedAt(v), "vehicle.units[7]");
  v = good;
  v.names[3] = "x";
  EXPECT_EQ(rejectedAt(v), "vehicle.names[3]");
  v = good;
  v.names[6] = std::string(65, 'j');
  EXPECT_EQ(rejectedAt(v), "vehicle.names[6]");
  v = good;
  v.names[2] = "";
  EXPECT_EQ(rejectedAt(v), "vehicle.names[2]");
  v = good;
  v.units.pop_back();
  EXPECT_EQ(rejectedAt(v), "vehicle.units");
  v = amsim::dds::guessVehicleFromSampleSize(20);
  v.names.push_back("q15");
  v.units.push_back("rad");
  EXPECT_EQ(rejectedAt(v), "vehicle.names");
  EXPECT_EQ(rejectedAt(VehicleDescription{}), "vehicle.names");
}

TEST(DdsVehicle, FillsTheVehicleSample) {
  VehicleDescription v = amsim::dds::guessVehicleFromSampleSize(9);
  v.names[6] = "shoulder_pitch";
  v.units[8] = "m";  // a prismatic joint
  amsim::v2::Vehicle out;
  amsim::dds::fillVehicle(out, "s-1", v);
  EXPECT_EQ(out.session_id(), "s-1");
  ASSERT_EQ(out.names().size(), 9u);
  ASSERT_EQ(out.units().size(), 9u);
  EXPECT_EQ(out.names()[6].to_string(), "shoulder_pitch");
  EXPECT_EQ(out.names()[8].to_string(), "q3");
  EXPECT_EQ(out.units()[8].to_string(), "m");
  EXPECT_EQ(out.units()[3].to_string(), "rad");
}

TEST(DdsTopicVersions, ParsesTheServeOption) {
  using amsim::dds::TopicVersions;
  EXPECT_EQ(amsim::dds::parseTopicVersions("v1"), TopicVersions::kV1);
  EXPECT_EQ(amsim::dds::parseTopicVersions("v2"), TopicVersions::kV2);
  EXPECT_EQ(amsim::dds::parseTopicVersions("both"), TopicVersions::kBoth);
  EXPECT_EQ(amsim::dds::parseTopicVersions("V2"), std::nullopt);
  EXPECT_EQ(amsim::dds::parseTopicVersions(""), std::nullopt);
  EXPECT_STREQ(amsim::dds::topicVersionsName(TopicVersions::kV2), "v2");
}

}  // namespace
