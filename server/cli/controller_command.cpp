// Reads each control request, rebuilds the ControlInput a built-in law sees (state,
// reference, nominal M0, C0 xi_dot, G0; as shortest round-trip text in JSON or as the
// doubles themselves in the binary encoding, so they are the same doubles either way) and
// answers with the law's output. Driving a session this way gives the same samples as the
// built-in law: the protocol carries everything a model-based law needs. It asks only for
// the fields the laws read.
#include "server/cli/controller_command.hpp"

#include "control/controller.hpp"
#include "server/engine/binary_control_frame.hpp"
#include "server/engine/control_request_format.hpp"
#include "server/io/json_read.hpp"
#include "server/io/json_text.hpp"
#include "server/io/scenario_json.hpp"
#include "server/net/controller_client.hpp"
#include "sim/core/error.hpp"

#ifdef AMSIM_HAVE_DDS
#include "server/dds/control_client.hpp"
#endif

#include <nlohmann/json.hpp>

#include <iostream>
#include <string>
#include <vector>

namespace amsim::cli {

namespace {

using nlohmann::json;

constexpr int kExitBadInput = 2;
constexpr int kExitFailed = 1;

// What the built-in laws read of a request (they form e and e_dot themselves).
constexpr std::uint32_t kLawFields = engine::kFieldTs | engine::kFieldXi | engine::kFieldXiDot |
                                     engine::kFieldXiRef | engine::kFieldXiRefDot | engine::kFieldXiRefDdot |
                                     engine::kFieldM0 | engine::kFieldC0Xidot | engine::kFieldG0;

struct ControllerOptions {
  std::string transport = "websocket";
  std::string encoding = "json";
  std::string fields;  // empty: kLawFields
  std::string session;
  std::string law;
  std::vector<std::string> sets;
  std::string server = "http://127.0.0.1:8080";
  std::string token;
  int dds_domain = 0;
  std::string dds_profile;
};

[[noreturn]] void fail(int code, const std::string& message) {
  std::cerr << "amsim controller: " << message << "\n";
  throw CLI::RuntimeError(code);
}

control::ControllerGains gainsOf(const ControllerOptions& o) {
  const control::ControllerType type = *control::controllerFromName(o.law);
  json doc = json::object();
  try {
    for (const std::string& set : o.sets) {
      const auto eq = set.find('=');
      if (eq == std::string::npos || eq == 0 || set.rfind("gains.", 0) != 0)
        fail(kExitBadInput, "--set '" + set + "' must look like gains.NAME=value (e.g. gains.k=60)");
      io::setPath(doc, set.substr(0, eq), set.substr(eq + 1));
    }
    const control::ControllerGains gains =
        doc.contains("gains") ? io::gainsFromJson(control::defaultGains(type), doc["gains"], "gains")
                              : control::defaultGains(type);
    control::Controller check(gains);  // validates
    return gains;
  } catch (const Error& e) {
    fail(kExitBadInput, std::string("invalid gains: ") + e.what());
  }
}

Vec8 vec8(const json& request, const char* key) {
  Vec8 v;
  const json& a = request.at(key);
  for (int i = 0; i < kDof; ++i) v[i] = a.at(i).get<double>();
  return v;
}

// The request fields to ask for: --fields, which must hold what the laws read, or just that.
std::uint32_t requestFieldsOf(const ControllerOptions& o) {
  if (o.fields.empty()) return kLawFields;
  std::uint32_t mask = 0;
  try {
    mask = engine::requestFieldMaskFromList(o.fields, "--fields");
  } catch (const Error& e) {
    fail(kExitBadInput, e.what());
  }
  for (const std::string& needed : engine::requestFieldNames(kLawFields & ~mask))
    fail(kExitBadInput, "--fields must include " + needed + ": the built-in laws read it");
  return mask;
}

// The ?encoding=&fields= of the controller socket's target.
std::string socketQuery(const ControllerOptions& o, std::uint32_t fields) {
  std::string names;
  for (const std::string& name : engine::requestFieldNames(fields)) names += (names.empty() ? "" : ",") + name;
  return "encoding=" + o.encoding + "&fields=" + names;
}

// A binary request (engine/binary_control_frame.hpp) as the law's input; throws
// std::runtime_error for a frame that is not one (which would be a server bug).
struct BinaryRequest {
  std::uint32_t link = 0;
  std::uint64_t seq = 0;
  double Ts = 0;
  control::ControlInput input;
};

BinaryRequest binaryRequestOf(const std::string& frame) {
  if (frame.size() < engine::kBinaryHeaderSize) throw std::runtime_error("a binary request shorter than its header");
  const engine::BinaryControlHeader h = engine::readBinaryControlHeader(frame.data());
  if (h.magic != engine::kRequestMagic || h.version != engine::kBinaryControlVersion)
    throw std::runtime_error("a binary frame that is not a version-1 control request");
  if (frame.size() != engine::kBinaryHeaderSize + 8 * static_cast<std::size_t>(h.count) ||
      h.count != engine::requestDoubles(h.mask))
    throw std::runtime_error("a binary request whose length does not match its header");
  if ((h.mask & kLawFields) != kLawFields) throw std::runtime_error("a binary request without the fields asked for");
  const auto read = [&](std::uint32_t bit, double* out, int n) {
    const char* p = frame.data() + *engine::requestFieldOffset(h.mask, bit);
    for (int i = 0; i < n; ++i) out[i] = engine::le::load<double>(p + 8 * i);
  };
  BinaryRequest r;
  r.link = h.link;
  r.seq = h.seq;
  read(engine::kFieldTs, &r.Ts, 1);
  read(engine::kFieldXi, r.input.xi.data(), kDof);
  read(engine::kFieldXiDot, r.input.xi_dot.data(), kDof);
  read(engine::kFieldXiRef, r.input.ref.pos.data(), kDof);
  read(engine::kFieldXiRefDot, r.input.ref.vel.data(), kDof);
  read(engine::kFieldXiRefDdot, r.input.ref.acc.data(), kDof);
  Eigen::Matrix<double, kDof, kDof, Eigen::RowMajor> M0;  // row-major on the wire
  read(engine::kFieldM0, M0.data(), kDof * kDof);
  r.input.nominal.M = M0;
  read(engine::kFieldC0Xidot, r.input.nominal.C_xidot.data(), kDof);
  read(engine::kFieldG0, r.input.nominal.G.data(), kDof);
  return r;
}

control::ControlInput inputOf(const json& r) {
  control::ControlInput in;
  in.xi = vec8(r, "xi");
  in.xi_dot = vec8(r, "xi_dot");
  in.ref.pos = vec8(r, "xi_ref");
  in.ref.vel = vec8(r, "xi_ref_dot");
  in.ref.acc = vec8(r, "xi_ref_ddot");
  const json& M = r.at("M0");
  for (int i = 0; i < kDof; ++i)
    for (int j = 0; j < kDof; ++j) in.nominal.M(i, j) = M.at(i).at(j).get<double>();
  in.nominal.C_xidot = vec8(r, "C0_xidot");
  in.nominal.G = vec8(r, "G0");
  return in;
}

void runWebSocket(const ControllerOptions& o, control::Controller& law) {
  const std::uint32_t fields = requestFieldsOf(o);
  std::optional<net::ControllerClient> client;
  try {
    client.emplace(o.server, o.session, o.token, socketQuery(o, fields));
  } catch (const std::exception& e) {
    fail(kExitFailed, e.what());
  }
  std::string reply;
  for (;;) {
    const std::optional<net::ControllerClient::Message> received = client->read();
    if (!received) fail(kExitFailed, "the server closed the controller socket before session " + o.session + " ended");
    if (received->binary) {
      BinaryRequest request;
      try {
        request = binaryRequestOf(received->data);
      } catch (const std::exception& e) {
        fail(kExitFailed, e.what());
      }
      const control::ControlOutput out = law.update(request.input, request.Ts);
      const auto command = engine::binaryCommandFrame(request.link, request.seq, out.tau.data());
      client->writeBinary(command.data(), command.size());
      continue;
    }
    const std::string& text = received->data;
    const json message = json::parse(text, nullptr, false);
    if (!message.is_object()) continue;
    const std::string type = message.value("type", "");
    if (type == "control_request") {
      const control::ControlOutput out = law.update(inputOf(message), message.at("Ts").get<double>());
      json u = json::array();
      for (int i = 0; i < kDof; ++i) u.push_back(out.tau[i]);
      reply = io::toText(json{{"op", "control"}, {"seq", message.at("seq")}, {"u", std::move(u)}});
      client->write(reply);
    } else if (type == "state") {
      const std::string state = message.value("state", "");
      if (state != "running" && state != "paused") {
        std::cerr << "amsim controller: session " << o.session << " is " << state
                  << (message.contains("reason") ? ": " + message["reason"].get<std::string>() : "") << "\n";
        return;
      }
    } else if (type == "deleted") {
      return;
    } else if (type == "error") {
      fail(kExitFailed, message.at("error").value("message", text));
    } else if (type == "control_ignored") {
      std::cerr << "amsim controller: command ignored: " << text << "\n";
    }
  }
}

void runDds(const ControllerOptions& o, control::Controller& law) {
#ifdef AMSIM_HAVE_DDS
  // The request carries the doubles themselves, so the law sees exactly what it would in process.
  const auto answer = [&law](const dds::ControlRequestView& r) { return law.update(r.input, r.Ts).tau; };
  std::string end;
  try {
    end = dds::runControlClient({o.dds_domain, o.dds_profile, o.session}, answer);
  } catch (const std::exception& e) {
    fail(kExitFailed, e.what());
  }
  std::cerr << "amsim controller: session " << o.session << " is " << end << "\n";
#else
  (void)o, (void)law;
  fail(kExitBadInput, "this build has no DDS; use --transport websocket");
#endif
}

}  // namespace

void addControllerCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "controller", "run a built-in law out of process as a session's external controller (exits 0 when the session ends)");
  auto o = std::make_shared<ControllerOptions>();
  cmd->add_option("--transport", o->transport, "websocket or dds")
      ->check(CLI::IsMember({"websocket", "dds"}))
      ->capture_default_str();
  cmd->add_option("--session", o->session, "the session id (controller.type = \"external\")")->required();
  cmd->add_option("--law", o->law, "anftsmc, nftsmc or smc")->required()->check(CLI::IsMember({"anftsmc", "nftsmc", "smc"}));
  auto* encoding = cmd->add_option("--encoding", o->encoding,
                  "the control requests' and commands' encoding on the controller socket: json or binary "
                  "(--transport websocket)")
      ->check(CLI::IsMember({"json", "binary"}))
      ->capture_default_str();
  auto* fields = cmd->add_option("--fields", o->fields,
                  "the request fields to ask for, comma-separated (default: what the laws read: "
                  "Ts,xi,xi_dot,xi_ref,xi_ref_dot,xi_ref_ddot,M0,C0_xidot,G0)");
  cmd->add_option("--set", o->sets, "override a gain: gains.NAME=value (repeatable), e.g. gains.k=60");
  cmd->add_option("--server", o->server, "the server for --transport websocket")->capture_default_str();
  cmd->add_option("--token", o->token, "the server's API token, if it has one");
  cmd->add_option("--dds-domain", o->dds_domain, "the DDS domain for --transport dds")->check(CLI::Range(0, 232));
  cmd->add_option("--dds-profile", o->dds_profile,
                  "Fast DDS XML profile for --transport dds (default: FASTRTPS_DEFAULT_PROFILES_FILE)");
  cmd->callback([o, encoding, fields] {
    if (o->transport == "dds" && (encoding->count() || fields->count()))
      fail(kExitBadInput, "--encoding and --fields are for --transport websocket (DDS carries the whole request as doubles)");
    control::Controller law(gainsOf(*o));
    if (o->transport == "dds") runDds(*o, law);
    else runWebSocket(*o, law);
  });
}

}  // namespace amsim::cli
