// The control request and command on the wire: the binary frame holds, byte for byte at
// the documented offsets, the doubles the JSON text spells; field selection leaves out
// exactly what was not asked for; bad binary commands are refused naming the field; the JSON
// command scan agrees with the full parse wherever it accepts; and an accepted command,
// binary or JSON, allocates nothing on its way into the session.
#include "server/engine/binary_control_frame.hpp"
#include "server/engine/client_channel.hpp"
#include "server/engine/control_request_format.hpp"
#include "server/engine/control_request_writer.hpp"
#include "server/engine/run_options.hpp"
#include "server/engine/session.hpp"
#include "server/net/control_command_scan.hpp"
#include "server/net/controller_protocol.hpp"
#include "server/net/json_body.hpp"
#include "sim/core/error.hpp"
#include "support/allocation_counter.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <string>

namespace amsim::engine {
namespace {

using nlohmann::json;

// A request input of random doubles (full 17-digit values, so a text round trip that lost
// a bit would show), with a -0.0 and a subnormal for good measure.
control::ControlInput sampleInput(int n = kDof) {
  control::ControlInput in;
  for (VecN* v : {&in.xi, &in.xi_dot, &in.ref.pos, &in.ref.vel, &in.ref.acc, &in.nominal.C_xidot, &in.nominal.G})
    v->resize(n);
  in.nominal.M.resize(n, n);
  std::mt19937_64 random(21);
  std::uniform_real_distribution<double> uniform(-2.0, 2.0);
  auto next = [&] { return uniform(random); };
  for (int i = 0; i < n; ++i) {
    in.xi[i] = next();
    in.xi_dot[i] = -next();
    in.ref.pos[i] = next() * 1e-3;
    in.ref.vel[i] = next() * 7e5;
    in.ref.acc[i] = -next();
    in.nominal.C_xidot[i] = next();
    in.nominal.G[i] = next() * 9.81;
    for (int j = 0; j < n; ++j) in.nominal.M(i, j) = next() + i - 2 * j;
  }
  in.xi[3] = -0.0;
  in.ref.pos[3] = 0.0;
  in.nominal.G[5] = 4.9e-324;
  return in;
}

constexpr double kT = 0.1234567890123;
constexpr double kTs = 1e-4;

bool sameBits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

// The doubles of each field in the JSON request (M0 row by row).
std::vector<double> jsonField(const json& request, const std::string& name) {
  std::vector<double> v;
  const json& f = request.at(name);
  if (f.is_number()) return {f.get<double>()};
  for (const json& x : f) {
    if (x.is_array()) {
      for (const json& y : x) v.push_back(y.get<double>());
    } else {
      v.push_back(x.get<double>());
    }
  }
  return v;
}

TEST(ControlRequest, BinaryFrameHoldsTheJsonDoublesAtTheDocumentedOffsets) {
  const control::ControlInput in = sampleInput();
  std::string text, frame;
  writeControlRequest(text, "abc123-7", 4711, kT, kTs, in);
  writeBinaryControlRequest(frame, 3, 4711, kT, kTs, in);
  const json request = json::parse(text);

  ASSERT_EQ(frame.size(), kBinaryHeaderSize + 8u * 138u);  // 2 scalars, 7 vectors of 8, M0, 2 vectors
  EXPECT_EQ(frame.substr(0, 4), "AMRQ");
  const BinaryControlHeader h = readBinaryControlHeader(frame.data());
  EXPECT_EQ(h.version, 1);
  EXPECT_EQ(h.count, 138);
  EXPECT_EQ(h.mask, 0xfffu);
  EXPECT_EQ(h.link, 3u);
  EXPECT_EQ(h.seq, 4711u);
  // The documented offsets of the full layout.
  const std::pair<const char*, std::size_t> offsets[] = {
      {"t", 24},          {"Ts", 32},          {"xi", 40},           {"xi_dot", 104}, {"xi_ref", 168},
      {"xi_ref_dot", 232}, {"xi_ref_ddot", 296}, {"e", 360},           {"e_dot", 424},  {"M0", 488},
      {"C0_xidot", 1000},  {"G0", 1064}};
  for (std::size_t i = 0; i < kRequestFields.size(); ++i) {
    const auto& [name, offset] = offsets[i];
    ASSERT_EQ(requestFieldOffset(h.mask, 1u << i, kDof), offset) << name;
    const std::vector<double> expected = jsonField(request, name);
    ASSERT_EQ(expected.size(), static_cast<std::size_t>(fieldDoubles(kRequestFields[i], kDof))) << name;
    for (std::size_t k = 0; k < expected.size(); ++k)
      EXPECT_TRUE(sameBits(le::load<double>(frame.data() + offset + 8 * k), expected[k])) << name << "[" << k << "]";
  }
  // And the JSON text's numbers are the input's own doubles (M0 row-major, e formed once).
  EXPECT_TRUE(sameBits(jsonField(request, "M0")[1], in.nominal.M(0, 1)));
  EXPECT_TRUE(sameBits(jsonField(request, "xi")[3], -0.0));
  EXPECT_TRUE(sameBits(jsonField(request, "G0")[5], 4.9e-324));
  EXPECT_TRUE(sameBits(jsonField(request, "e")[2], in.xi[2] - in.ref.pos[2]));
}

TEST(ControlRequest, FieldSelectionLeavesOutWhatWasNotAsked) {
  const control::ControlInput in = sampleInput();
  const std::uint32_t mask = requestFieldMaskFromList("xi,xi_dot,e,e_dot,M0", "fields");
  EXPECT_EQ(mask, kFieldXi | kFieldXiDot | kFieldE | kFieldEDot | kFieldM0);
  EXPECT_EQ(requestDoubles(mask, kDof), 96);

  std::string text, frame, full;
  writeControlRequest(text, "abc123-7", 9, kT, kTs, in, mask);
  writeControlRequest(full, "abc123-7", 9, kT, kTs, in);
  const json request = json::parse(text);
  std::set<std::string> keys;
  for (const auto& [k, v] : request.items()) keys.insert(k);
  EXPECT_EQ(keys, (std::set<std::string>{"type", "session", "seq", "xi", "xi_dot", "e", "e_dot", "M0"}));
  // What is sent is what the full request says.
  const json all = json::parse(full);
  for (const char* name : {"xi", "xi_dot", "e", "e_dot", "M0"}) EXPECT_EQ(request[name], all[name]) << name;

  writeBinaryControlRequest(frame, 0, 9, kT, kTs, in, mask);
  ASSERT_EQ(frame.size(), 24u + 8u * 96u);
  const BinaryControlHeader h = readBinaryControlHeader(frame.data());
  EXPECT_EQ(h.mask, mask);
  EXPECT_EQ(h.count, 96);
  EXPECT_EQ(requestFieldOffset(mask, kFieldXi, kDof), 24u);
  EXPECT_EQ(requestFieldOffset(mask, kFieldE, kDof), 24u + 128u);
  EXPECT_EQ(requestFieldOffset(mask, kFieldM0, kDof), 24u + 256u);
  EXPECT_FALSE(requestFieldOffset(mask, kFieldG0, kDof));
  EXPECT_TRUE(sameBits(le::load<double>(frame.data() + 24 + 256 + 8 * 9), in.nominal.M(1, 1)));
  EXPECT_EQ(requestFieldNames(mask), (std::vector<std::string>{"xi", "xi_dot", "e", "e_dot", "M0"}));
}

// A vehicle of 9 coordinates (6 + 3 joints): every vector has 9 numbers and M0 is 9 x 9 in
// JSON; the binary request is version 2, whose 32-byte header says 9, and holds the same
// doubles at the offsets the field sizes give.
TEST(ControlRequest, AnyCoordinateCountInJsonAndVersion2Binary) {
  constexpr int n = 9;
  const control::ControlInput in = sampleInput(n);
  std::string text, frame;
  writeControlRequest(text, "abc123-7", 42, kT, kTs, in);
  writeBinaryControlRequest(frame, 1, 42, kT, kTs, in);
  const json request = json::parse(text);
  EXPECT_EQ(request["xi"].size(), 9u);
  EXPECT_EQ(request["G0"].size(), 9u);
  ASSERT_EQ(request["M0"].size(), 9u);
  EXPECT_EQ(request["M0"][8].size(), 9u);
  EXPECT_TRUE(sameBits(request["M0"][2][7].get<double>(), in.nominal.M(2, 7))) << "row-major";

  const int count = 2 + 9 * n + n * n;  // t, Ts, nine vectors, M0
  EXPECT_EQ(requestDoubles(kAllRequestFields, n), count);
  ASSERT_EQ(frame.size(), 32u + 8u * count);
  const auto h = readBinaryRequestHeader(frame);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->version, 2);
  EXPECT_EQ(h->coordinates, 9);
  EXPECT_EQ(h->count, count);
  EXPECT_EQ(h->mask, kAllRequestFields);
  EXPECT_EQ(h->link, 1u);
  EXPECT_EQ(h->seq, 42u);
  for (int b = 26; b < 32; ++b) EXPECT_EQ(frame[static_cast<std::size_t>(b)], '\0') << "padding byte " << b;
  EXPECT_EQ(requestFieldOffset(kAllRequestFields, kFieldT, n), 32u);
  EXPECT_EQ(requestFieldOffset(kAllRequestFields, kFieldXi, n), 48u);
  EXPECT_EQ(requestFieldOffset(kAllRequestFields, kFieldM0, n), 48u + 7u * 72u);
  EXPECT_EQ(requestFieldOffset(kAllRequestFields, kFieldG0, n), 48u + 7u * 72u + 648u + 72u);
  for (std::size_t i = 0; i < kRequestFields.size(); ++i) {
    const char* name = kRequestFields[i].name;
    const std::size_t offset = *requestFieldOffset(kAllRequestFields, 1u << i, n);
    const std::vector<double> expected = jsonField(request, name);
    ASSERT_EQ(expected.size(), static_cast<std::size_t>(fieldDoubles(kRequestFields[i], n))) << name;
    for (std::size_t k = 0; k < expected.size(); ++k)
      EXPECT_TRUE(sameBits(le::load<double>(frame.data() + offset + 8 * k), expected[k])) << name << "[" << k << "]";
  }
  // An 8-coordinate request stays version 1 with its 24-byte header.
  std::string eight;
  writeBinaryControlRequest(eight, 0, 1, kT, kTs, sampleInput());
  EXPECT_EQ(readBinaryRequestHeader(eight)->version, 1);
  EXPECT_EQ(readBinaryRequestHeader(eight)->coordinates, 8);
  EXPECT_EQ(eight.size(), 24u + 8u * 138u);
  EXPECT_FALSE(readBinaryRequestHeader(frame.substr(0, 30))) << "a version 2 header is 32 bytes";
}

TEST(ControlRequest, FieldListsNameTheFieldAtFault) {
  try {
    requestFieldMaskFromList("xi,xi_dott,M0", "fields");
    FAIL() << "accepted an unknown field";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), "unknown_field");
    EXPECT_EQ(e.path(), "fields");
    EXPECT_NE(std::string(e.what()).find("'xi_dott'"), std::string::npos) << e.what();
  }
  try {
    requestFieldMask({"xi", "M"}, "fields", true);
    FAIL() << "accepted an unknown field";
  } catch (const Error& e) {
    EXPECT_EQ(e.path(), "fields.1");
  }
  for (const char* bad : {"", "xi,,M0", "xi,"}) {
    try {
      requestFieldMaskFromList(bad, "fields");
      FAIL() << "accepted '" << bad << "'";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), "invalid_value") << bad;
    }
  }
  // The envelope is always sent: naming it is allowed and changes nothing.
  EXPECT_EQ(requestFieldMaskFromList("seq,xi,type,session", "fields"), kFieldXi);
  EXPECT_THROW(controlEncodingFromName("msgpack", "encoding"), Error);
  EXPECT_EQ(controlEncodingFromName("binary", "encoding"), ControlEncoding::kBinary);
}

// ------------------------------------------------------------------ binary commands

std::string commandFrame(std::uint32_t link, std::uint64_t seq, const double* u, int count = kDof) {
  const auto f = binaryCommandFrame(link, seq, u, count);
  return std::string(f.data(), f.size());
}

void expectRefused(const std::string& frame, const std::string& code, const std::string& path) {
  try {
    readBinaryCommand(frame);
    FAIL() << "accepted a frame that should be refused with " << code;
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), code) << e.what();
    EXPECT_EQ(e.path(), path) << e.what();
  }
}

TEST(BinaryCommand, ReadsBackWhatWasWritten) {
  const double u[kDof] = {1.5, -2.25, 1e-300, -0.0, 3.0, 4.0, 5.0, 6.0};
  const std::string frame = commandFrame(2, 123456789012345ull, u);
  ASSERT_EQ(frame.size(), 88u);
  EXPECT_EQ(frame.substr(0, 4), "AMCM");
  const BinaryCommand c = readBinaryCommand(frame);
  EXPECT_EQ(c.link, 2u);
  EXPECT_EQ(c.seq, 123456789012345ull);
  ASSERT_EQ(c.count, 8u);
  for (int i = 0; i < kDof; ++i) EXPECT_TRUE(sameBits(c.u[i], u[i])) << i;
}

TEST(BinaryCommand, CarriesAnyCountAsVersion1) {
  const double u[11] = {1, 2, 3, 4, 5, 6, 7, 8, 9, -0.0, 11};
  const std::string frame = commandFrame(0, 77, u, 11);
  ASSERT_EQ(frame.size(), 24u + 88u);
  EXPECT_EQ(readBinaryControlHeader(frame.data()).version, 1);
  const BinaryCommand c = readBinaryCommand(frame);
  ASSERT_EQ(c.count, 11u);
  for (int i = 0; i < 11; ++i) EXPECT_TRUE(sameBits(c.u[i], u[i])) << i;
  EXPECT_THROW(binaryCommandFrame(0, 1, u, kMaxCoordinates + 1), std::invalid_argument);
}

TEST(BinaryCommand, RefusesFramesThatAreNotCommandsNamingTheField) {
  const double u[kDof] = {};
  const std::string good = commandFrame(0, 1, u);
  expectRefused(good.substr(0, 10), "invalid_length", "");
  expectRefused(good + std::string(8, '\0'), "invalid_length", "");  // 96 bytes, count says 8
  expectRefused(good.substr(0, 80), "invalid_length", "");
  std::string magic = good;
  magic[3] = 'X';
  expectRefused(magic, "invalid_value", "magic");
  std::string request = good;
  request.replace(0, 4, "AMRQ");
  expectRefused(request, "invalid_value", "magic");
  std::string version = good;
  le::store<std::uint16_t>(version.data() + 4, 2);
  expectRefused(version, "unsupported_version", "version");
  std::string mask = good;
  le::store<std::uint32_t>(mask.data() + 8, 3);
  expectRefused(mask, "invalid_value", "mask");
  // 7 float64 with a count that says so: a command, whose u the session refuses (as JSON's).
  std::string seven = good.substr(0, 80);
  le::store<std::uint16_t>(seven.data() + 6, 7);
  EXPECT_EQ(readBinaryCommand(seven).count, 7u);
}

// ------------------------------------------------------------------ the JSON command scan

// Whatever the scan accepts, the full parse reads as the same command.
void expectScanAgrees(const std::string& text) {
  const auto scanned = net::scanControlCommand(text);
  ASSERT_TRUE(scanned) << text;
  const json dom = net::parseJsonBody(text);
  ASSERT_TRUE(dom["seq"].is_number_unsigned()) << text;
  EXPECT_EQ(dom["seq"].get<std::uint64_t>(), scanned->seq) << text;
  ASSERT_EQ(dom["u"].size(), static_cast<std::size_t>(scanned->count));
  for (int i = 0; i < scanned->count; ++i)
    EXPECT_TRUE(sameBits(dom["u"][i].get<double>(), scanned->u[i])) << text << " u[" << i << "]";
}

TEST(ControlCommandScan, AcceptsWellFormedCommandsAsTheFullParseReadsThem) {
  expectScanAgrees(R"({"op":"control","seq":0,"u":[0,0,0,0,0,0,0,0]})");
  expectScanAgrees(" \t\r\n{ \"u\" : [ 1 , -2.5e3 , 3E-2 , 0.1 , -0 , 1e-320 , 18446744073709551616 , -9223372036854775809 ] ,"
                   " \"seq\" : 18446744073709551615 , \"op\" : \"control\" } \n");
  expectScanAgrees(R"({"seq":7,"op":"control","u":[1.7976931348623157e308,-4.9e-324,123456789012345678901234567890,)"
                   R"(0.30000000000000004,9007199254740993,-9007199254740993,2.5e+10,1E0]})");
  // Any vehicle's count, 1 to 20: whether it is the session's, the session says.
  expectScanAgrees(R"({"op":"control","seq":3,"u":[0,0,0,0,0,0,0]})");
  expectScanAgrees(R"({"op":"control","seq":3,"u":[1,2,3,4,5,6,7,8,9.5]})");
  expectScanAgrees(R"({"op":"control","seq":3,"u":[0.5]})");
  expectScanAgrees(R"({"op":"control","seq":3,"u":[1,2,3,4,5,6,7,8,9,10,11,12,13,14,15,16,17,18,19,20]})");
  EXPECT_EQ(net::scanControlCommand(R"({"op":"control","seq":3,"u":[1,2,3,4,5,6,7,8,9.5]})")->count, 9);
  // "-0" is an integer to the full parse, hence +0.0; the scan reads it so too.
  const auto zero = net::scanControlCommand(R"({"op":"control","seq":1,"u":[-0,-0.0,0,0,0,0,0,0]})");
  ASSERT_TRUE(zero);
  EXPECT_FALSE(std::signbit(zero->u[0]));
  EXPECT_TRUE(std::signbit(zero->u[1]));
}

TEST(ControlCommandScan, LeavesEverythingElseToTheFullParse) {
  for (const char* text : {
           "",
           "{}",
           R"({"op":"control","seq":1,"u":[]})",                         // no number
           R"({"op":"control","seq":1,"u":[0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0,0]})",  // 21: more than any vehicle
           R"({"op":"control","seq":1,"u":[0,0,0,null,0,0,0,0]})",       // NaN as JSON prints it
           R"({"op":"control","seq":1,"u":[0,0,0,1e999,0,0,0,0]})",      // overflow
           R"({"op":"control","seq":1,"u":[0,0,0,1e-400,0,0,0,0]})",     // underflow to 0
           R"({"op":"control","seq":1,"u":[0,0,0,01,0,0,0,0]})",         // not JSON
           R"({"op":"control","seq":1,"u":[0,0,0,.5,0,0,0,0]})",
           R"({"op":"control","seq":1,"u":[0,0,0,1.,0,0,0,0]})",
           R"({"op":"control","seq":1,"u":[0,0,0,+1,0,0,0,0]})",
           R"({"op":"control","seq":1,"u":[0,0,0,NaN,0,0,0,0]})",
           R"({"op":"control","seq":1,"u":[0,0,0,"1",0,0,0,0]})",
           R"({"op":"control","seq":-1,"u":[0,0,0,0,0,0,0,0]})",
           R"({"op":"control","seq":1.0,"u":[0,0,0,0,0,0,0,0]})",
           R"({"op":"control","seq":1e2,"u":[0,0,0,0,0,0,0,0]})",
           R"({"op":"control","seq":18446744073709551616,"u":[0,0,0,0,0,0,0,0]})",
           R"({"op":"control","seq":1,"u":[0,0,0,0,0,0,0,0],"id":3})",   // another member
           R"({"op":"control","seq":1,"seq":2,"u":[0,0,0,0,0,0,0,0]})",  // twice
           R"({"o\u0070":"control","seq":1,"u":[0,0,0,0,0,0,0,0]})",     // an escape
           R"({"op":"Control","seq":1,"u":[0,0,0,0,0,0,0,0]})",
           R"({"op":"control","seq":1,"u":[0,0,0,0,0,0,0,0]} x)",
           R"({"op":"control","seq":1,"u":[0,0,0,0,0,0,0,0],})",
           R"({"op":"control","seq":1})",
           R"([{"op":"control","seq":1,"u":[0,0,0,0,0,0,0,0]}])",
           "\xEF\xBB\xBF{\"op\":\"control\",\"seq\":1,\"u\":[0,0,0,0,0,0,0,0]}",  // a BOM
       })
    EXPECT_FALSE(net::scanControlCommand(text)) << text;
}

// ------------------------------------------------------------------ the command path

// A fast lockstep external session at its first control instant, with a controller
// attached in `format`.
struct ExternalSessionAtInstant {
  // `model`: the scenario's "model" (a URDF vehicle), or null for the paper's.
  explicit ExternalSessionAtInstant(ControlRequestFormat format, const json& model = nullptr) {
    json scenario = {{"preset", "paper"}, {"duration", 0.01}, {"dt", 0.001}, {"controller", {{"type", "external"}}}};
    if (!model.is_null()) scenario["model"] = model;
    SessionSpec spec = parseSessionSpec(json{{"scenario", scenario}, {"mode", "fast"}}, ServerDefaults{});
    session = std::make_shared<Session>("test-1", std::move(spec), SessionLimits{}, nullptr);
    channel = std::make_shared<ClientChannel>(64, counters, nullptr);
    protocol = std::make_unique<net::ControllerProtocol>(session, channel, format);
    EXPECT_FALSE(protocol->attach());
    advance();
  }
  // Runs to the next instant (which publishes its request) and takes that request.
  void advance() {
    std::uint64_t steps = 0;
    session->runBatch(std::chrono::seconds(1), steps);
    request.reset();
    while (auto frame = channel->pop())
      if (frame->frame->rfind("{\"type\":\"state\"", 0) != 0) request = std::move(*frame);
  }

  TelemetryCounters counters;
  std::shared_ptr<Session> session;
  std::shared_ptr<ClientChannel> channel;
  std::unique_ptr<net::ControllerProtocol> protocol;
  std::optional<OutgoingFrame> request;
};

TEST(CommandPath, ABinaryCommandAllocatesNothingOnItsWayIn) {
  ControlRequestFormat format;
  format.encoding = ControlEncoding::kBinary;
  ExternalSessionAtInstant s(format);
  const double u[kDof] = {0, 0, 19.62, 0, 0, 0, 0, 0};
  for (int instant = 0; instant < 3; ++instant) {
    ASSERT_TRUE(s.request && s.request->binary) << "a binary request is waiting";
    const BinaryControlHeader h = readBinaryControlHeader(s.request->frame->data());
    const auto command = binaryCommandFrame(h.link, h.seq, u, kDof);
    const std::string_view frame(command.data(), command.size());
    long allocations = 0;
    std::optional<std::string> reply;
    {
      test::AllocationCounter counter;
      reply = s.protocol->handleBinary(frame);
      allocations = counter.count();
    }
    EXPECT_FALSE(reply) << *reply;
    EXPECT_EQ(allocations, 0) << "instant " << instant;
    s.advance();
  }
  EXPECT_EQ(s.session->controllerLink()["commands"], 3);
}

TEST(CommandPath, AWellFormedJsonCommandAllocatesNothingOnItsWayIn) {
  ExternalSessionAtInstant s(ControlRequestFormat{});
  for (int instant = 0; instant < 3; ++instant) {
    ASSERT_TRUE(s.request && !s.request->binary);
    const std::uint64_t seq = json::parse(*s.request->frame)["seq"].get<std::uint64_t>();
    const std::string text = R"({"op": "control", "seq": )" + std::to_string(seq) + R"(, "u": [0, 0, 19.62, 0, 0, 0, 0, 0]})";
    long allocations = 0;
    std::optional<std::string> reply;
    {
      test::AllocationCounter counter;
      reply = s.protocol->handle(text);
      allocations = counter.count();
    }
    EXPECT_FALSE(reply) << *reply;
    EXPECT_EQ(allocations, 0) << "instant " << instant;
    s.advance();
  }
  EXPECT_EQ(s.session->controllerLink()["commands"], 3);
}

// The way out: once the first instants have made their buffers, an instant (its step, its
// request rendered and queued for the controller) allocates nothing, in either encoding.
TEST(RequestPath, AnInstantAndItsRequestAllocateNothingOnceWarm) {
  for (const ControlEncoding encoding : {ControlEncoding::kJson, ControlEncoding::kBinary}) {
    ControlRequestFormat format;
    format.encoding = encoding;
    ExternalSessionAtInstant s(format);
    const double u[kDof] = {0, 0, 19.62, 0, 0, 0, 0, 0};
    for (int instant = 0; instant < 8; ++instant) {
      ASSERT_TRUE(s.request) << "a request is waiting at instant " << instant;
      const std::uint64_t seq = s.request->binary ? readBinaryControlHeader(s.request->frame->data()).seq
                                                  : json::parse(*s.request->frame)["seq"].get<std::uint64_t>();
      ASSERT_TRUE(s.session->submitControl(seq, u, kDof)["accepted"].get<bool>());
      s.request.reset();  // written: the socket lets go of it
      long allocations = 0;
      {
        test::AllocationCounter counter;
        std::uint64_t steps = 0;
        s.session->runBatch(std::chrono::seconds(1), steps);
        allocations = counter.count();
      }
      while (auto frame = s.channel->pop()) {
        if (frame->frame->rfind("{\"type\":\"state\"", 0) != 0) s.request = std::move(*frame);
      }
      if (instant >= 3) {
        EXPECT_EQ(allocations, 0) << "instant " << instant << (encoding == ControlEncoding::kBinary ? " (binary)" : " (json)");
      }
    }
  }
}

TEST(CommandPath, JsonSentAsABinaryFrameIsReadAsJson) {
  ExternalSessionAtInstant s(ControlRequestFormat{});
  EXPECT_FALSE(s.protocol->handleBinary(" {\"op\": \"control\", \"seq\": 0, \"u\": [0, 0, 19.62, 0, 0, 0, 0, 0]}"));
  const json bad = json::parse(s.protocol->handleBinary("{\"op\": \"control\", \"seq\": 0, \"u\": [0]}").value());
  EXPECT_EQ(bad["error"]["path"], "u") << "the JSON path's own error";
  EXPECT_EQ(s.session->controllerLink()["commands"], 1);
}

TEST(CommandPath, BadBinaryCommandsGetTheJsonPathsErrorsAndLoseNothingAccepted) {
  ControlRequestFormat format;
  format.encoding = ControlEncoding::kBinary;
  ExternalSessionAtInstant s(format);
  const double zero[kDof] = {};
  double nan[kDof] = {};
  nan[3] = std::numeric_limits<double>::quiet_NaN();
  const auto reply = [&](const std::string& frame) { return json::parse(s.protocol->handleBinary(frame).value()); };

  const json wrong_seq = reply(commandFrame(0, 5, zero));
  EXPECT_EQ(wrong_seq["type"], "control_ignored");
  EXPECT_EQ(wrong_seq["seq"], 5);
  EXPECT_EQ(wrong_seq["awaited"], 0);
  const json not_finite = reply(commandFrame(0, 0, nan));
  EXPECT_EQ(not_finite["type"], "error");
  EXPECT_EQ(not_finite["status"], 400);
  EXPECT_EQ(not_finite["error"]["code"], "out_of_range");
  EXPECT_EQ(not_finite["error"]["path"], "u.3");
  const json link = reply(commandFrame(4, 0, zero));
  EXPECT_EQ(link["status"], 409);
  EXPECT_EQ(link["error"]["path"], "link");
  std::string seven = commandFrame(0, 0, zero).substr(0, 80);
  le::store<std::uint16_t>(seven.data() + 6, 7);
  const json short_u = reply(seven);
  EXPECT_EQ(short_u["error"]["code"], "invalid_length");
  EXPECT_EQ(short_u["error"]["path"], "u");
  EXPECT_EQ(reply("AMCM")["error"]["code"], "invalid_length");

  // The good one is accepted, and a bad frame after it takes nothing away.
  EXPECT_FALSE(s.protocol->handleBinary(commandFrame(0, 0, zero)));
  EXPECT_EQ(reply(commandFrame(0, 0, nan))["error"]["path"], "u.3");
  s.advance();
  const json link_state = s.session->controllerLink();
  EXPECT_EQ(link_state["commands"], 1);
  EXPECT_EQ(link_state["ignored"], 1);
  EXPECT_EQ(link_state["rejected"], 3);  // NaN twice, 7 numbers once (as a JSON u would count)
  EXPECT_EQ(link_state["applied"], 1);
  ASSERT_TRUE(s.request);
  EXPECT_EQ(readBinaryControlHeader(s.request->frame->data()).seq, 1u) << "the run went on";
}


// ------------------------------------------------------------------ a 9-coordinate vehicle

std::string modelText(const std::string& name) {
  std::ifstream in(std::string(AMSIM_MODELS_DIR) + "/" + name);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

const json& arm3() {
  static const json model = {{"urdf_text", modelText("arm3_pyp.urdf")}};
  return model;
}

// A session of models/arm3_pyp.urdf (9 coordinates) asks with 9-element vectors, takes a u
// of 9 numbers over JSON and binary, allocating nothing, and refuses any other length
// naming the field, the count it got and the vehicle's coordinates.
TEST(NineCoordinates, RequestsAndCommandsAreSizedToTheVehicle) {
  for (const ControlEncoding encoding : {ControlEncoding::kJson, ControlEncoding::kBinary}) {
    ControlRequestFormat format;
    format.encoding = encoding;
    ExternalSessionAtInstant s(format, arm3());
    const bool binary = encoding == ControlEncoding::kBinary;
    for (int instant = 0; instant < 3; ++instant) {
      ASSERT_TRUE(s.request && s.request->binary == binary);
      std::uint64_t seq = 0;
      if (binary) {
        const auto h = readBinaryRequestHeader(*s.request->frame);
        ASSERT_TRUE(h);
        EXPECT_EQ(h->version, 2);
        EXPECT_EQ(h->coordinates, 9);
        seq = h->seq;
      } else {
        const json request = json::parse(*s.request->frame);
        EXPECT_EQ(request["xi"].size(), 9u);
        EXPECT_EQ(request["M0"].size(), 9u);
        seq = request["seq"].get<std::uint64_t>();
      }
      const double eight[8] = {};
      const json refused = json::parse(
          (binary ? s.protocol->handleBinary(commandFrame(0, seq, eight, 8))
                  : s.protocol->handle(R"({"op":"control","seq":)" + std::to_string(seq) + R"(,"u":[0,0,0,0,0,0,0,0]})"))
              .value());
      EXPECT_EQ(refused["error"]["code"], "invalid_length");
      EXPECT_EQ(refused["error"]["path"], "u");
      EXPECT_EQ(refused["error"]["message"],
                "u has 8 values; the vehicle has 9 coordinates (x, y, z, phi, theta, psi, shoulder_pitch, wrist_yaw, "
                "wrist_pitch): one number per coordinate");

      const double u[9] = {0, 0, 25, 0, 0, 0, 0, 0, 0};
      const std::string text = R"({"op": "control", "seq": )" + std::to_string(seq) + R"(, "u": [0, 0, 25, 0, 0, 0, 0, 0, 0]})";
      const std::string frame = commandFrame(0, seq, u, 9);
      long allocations = 0;
      std::optional<std::string> reply;
      {
        test::AllocationCounter counter;
        reply = binary ? s.protocol->handleBinary(frame) : s.protocol->handle(text);
        allocations = counter.count();
      }
      EXPECT_FALSE(reply) << *reply;
      EXPECT_EQ(allocations, 0) << "instant " << instant;
      s.advance();
    }
    const json link = s.session->controllerLink();
    EXPECT_EQ(link["commands"], 3);
    EXPECT_EQ(link["rejected"], 3);
  }
}

// A replay body's controls must hold the vehicle's count of u values.
TEST(NineCoordinates, AReplayLogOfAnotherLengthIsRefusedNamingTheEntry) {
  json body = {{"scenario", {{"model", arm3()}, {"duration", 0.01}, {"dt", 0.001}, {"controller", {{"type", "external"}}}}},
               {"controls", json::array({{{"step", 0u}, {"seq", 0u}, {"u", json::array({0, 0, 9.81, 0, 0, 0, 0, 0, 0})}},
                                         {{"step", 1u}, {"seq", 1u}, {"u", json::array({0, 0, 9.81, 0, 0, 0, 0, 0})}}})}};
  try {
    parseSessionSpec(body, ServerDefaults{});
    FAIL() << "accepted an 8-value u for 9 coordinates";
  } catch (const Error& e) {
    EXPECT_EQ(e.path(), "controls.1.u");
    EXPECT_EQ(e.code(), "invalid_length");
  }
  body["controls"][1]["u"].push_back(0);
  const SessionSpec spec = parseSessionSpec(body, ServerDefaults{});
  EXPECT_EQ(spec.options.replay_controls->at(1).u.size(), 9);
}


// A log from elsewhere than a checked replay body (an archive) whose u has another length
// than the vehicle's fails the session naming the step, rather than reaching the plant.
TEST(NineCoordinates, ALoggedUOfAnotherLengthFailsTheReplayNamingTheStep) {
  SessionSpec spec = parseSessionSpec(
      json{{"scenario", {{"model", arm3()}, {"duration", 0.01}, {"dt", 0.001}, {"controller", {{"type", "external"}}}}},
           {"mode", "fast"}},
      ServerDefaults{});
  AppliedControl logged;
  logged.u = VecN::Zero(kDof);
  spec.options.replay_controls = std::vector<AppliedControl>{logged};
  const auto session = std::make_shared<Session>("test-3", std::move(spec), SessionLimits{}, nullptr);
  std::uint64_t steps = 0;
  session->runBatch(std::chrono::seconds(1), steps);
  EXPECT_EQ(session->state(), SessionState::kFailed);
  EXPECT_EQ(session->describe().value("reason", ""),
            "the applied-control log's u at step 0 has 8 values; the vehicle has 9 coordinates");
}

}  // namespace
}  // namespace amsim::engine
