// Reads each control request, rebuilds the ControlInput a built-in law sees (state,
// reference, nominal M0, C0 xi_dot, G0; as shortest round-trip text in JSON or as the
// doubles themselves in the binary encoding, so they are the same doubles either way) and
// answers with the law's output. Driving a session this way gives the same samples as the
// built-in law: the protocol carries everything a model-based law needs. It asks only for
// the fields the laws read. One process may drive many sessions (--session repeated), each
// with a law of its own, as a test rig on another computer would; on exit it reports each
// session's end and the controller's own view of its timing (request inter-arrival).
#include "server/cli/controller_command.hpp"

#include "control/controller.hpp"
#include "server/engine/binary_control_frame.hpp"
#include "server/engine/control_request_format.hpp"
#include "server/engine/lateness_histogram.hpp"
#include "server/io/json_read.hpp"
#include "server/io/json_text.hpp"
#include "server/io/scenario_json.hpp"
#include "server/io/set_path.hpp"
#include "server/net/controller_client.hpp"
#include "sim/core/error.hpp"

#ifdef AMSIM_HAVE_DDS
#include "server/dds/control_client.hpp"
#endif

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <iostream>
#include <mutex>
#include <string>
#include <thread>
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
  std::vector<std::string> sessions;
  std::string law;
  std::string stats_file;  // --stats: the per-session report as JSON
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

// One session this process drives: its law, and what the controller saw of it.
struct DrivenSession {
  DrivenSession(std::string session_id, const control::ControllerGains& gains)
      : id(std::move(session_id)), law(gains) {}
  std::string id;
  control::Controller law;
  std::string end;    // its final state once it ended ("" while it runs, or if the link failed)
  std::string error;  // why this process stopped driving it, if not because it ended
  std::uint64_t answered = 0;
  // Time between consecutive requests as they reached the law: the controller's own
  // view of the jitter it has to live with.
  engine::LatenessHistogram inter_arrival;
  std::chrono::steady_clock::time_point last_request{};

  VecN answer(const control::ControlInput& input, double Ts) {
    const auto now = std::chrono::steady_clock::now();
    if (answered > 0) inter_arrival.add(std::chrono::duration<double>(now - last_request).count());
    last_request = now;
    ++answered;
    return law.update(input, Ts).tau;
  }
};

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

VecN vec8(const json& request, const char* key) {
  VecN v;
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

// Drives one session over its controller socket until it ends; throws std::runtime_error
// when the link fails.
void driveOverWebSocket(const ControllerOptions& o, std::uint32_t fields, DrivenSession& session) {
  net::ControllerClient client(o.server, session.id, o.token, socketQuery(o, fields));
  std::string reply;
  for (;;) {
    const std::optional<net::ControllerClient::Message> received = client.read();
    if (!received) throw std::runtime_error("the server closed the controller socket before the session ended");
    if (received->binary) {
      const BinaryRequest request = binaryRequestOf(received->data);
      const VecN u = session.answer(request.input, request.Ts);
      const auto command = engine::binaryCommandFrame(request.link, request.seq, u.data());
      client.writeBinary(command.data(), command.size());
      continue;
    }
    const std::string& text = received->data;
    const json message = json::parse(text, nullptr, false);
    if (!message.is_object()) continue;
    const std::string type = message.value("type", "");
    if (type == "control_request") {
      const VecN tau = session.answer(inputOf(message), message.at("Ts").get<double>());
      json u = json::array();
      for (int i = 0; i < kDof; ++i) u.push_back(tau[i]);
      reply = io::toText(json{{"op", "control"}, {"seq", message.at("seq")}, {"u", std::move(u)}});
      client.write(reply);
    } else if (type == "state") {
      const std::string state = message.value("state", "");
      if (state != "running" && state != "paused") {
        session.end = state;
        if (message.contains("reason") && message["reason"].is_string() && !message["reason"].get<std::string>().empty())
          session.end += ": " + message["reason"].get<std::string>();
        return;
      }
    } else if (type == "deleted") {
      session.end = "deleted";
      return;
    } else if (type == "error") {
      throw std::runtime_error(message.at("error").value("message", text));
    } else if (type == "control_ignored") {
      std::cerr << "amsim controller: session " << session.id << ": command ignored: " << text << "\n";
    }
  }
}

// A thread per session: each blocks on its own socket, so one slow session never delays
// another's answers.
void runWebSocket(const ControllerOptions& o, std::vector<DrivenSession>& sessions) {
  const std::uint32_t fields = requestFieldsOf(o);
  const auto drive = [&](DrivenSession& session) {
    try {
      driveOverWebSocket(o, fields, session);
    } catch (const std::exception& e) {
      session.error = e.what();
    }
  };
  if (sessions.size() == 1) return drive(sessions.front());
  std::vector<std::thread> threads;
  threads.reserve(sessions.size());
  for (auto& session : sessions) threads.emplace_back(drive, std::ref(session));
  for (auto& t : threads) t.join();
}

void runDds(const ControllerOptions& o, std::vector<DrivenSession>& sessions) {
#ifdef AMSIM_HAVE_DDS
  // The request carries the doubles themselves, so the law sees exactly what it would in process.
  const dds::SessionLaw answer = [&sessions](std::size_t i, const dds::ControlRequestView& r) {
    return sessions[i].answer(r.input, r.Ts);
  };
  std::vector<std::string> ends;
  try {
    ends = dds::runControlClient({o.dds_domain, o.dds_profile, o.sessions}, answer);
  } catch (const std::exception& e) {
    fail(kExitFailed, e.what());
  }
  for (std::size_t i = 0; i < sessions.size(); ++i) sessions[i].end = ends[i];
#else
  (void)o, (void)sessions;
  fail(kExitBadInput, "this build has no DDS; use --transport websocket");
#endif
}

json histogramJson(const engine::LatenessHistogram& h) {
  return {{"count", h.count()},
          {"p50", h.quantile(0.5)},
          {"p99", h.quantile(0.99)},
          {"max", h.max()},
          {"resolution", engine::LatenessHistogram::resolution()}};
}

// One line per session on stderr, and the same as JSON in --stats FILE.
void report(const ControllerOptions& o, const std::vector<DrivenSession>& sessions) {
  json list = json::array();
  for (const auto& s : sessions) {
    std::cerr << "amsim controller: session " << s.id << " is "
              << (s.error.empty() ? s.end : "not driven to its end: " + s.error) << " (" << s.answered
              << " requests answered, inter-arrival p50 " << s.inter_arrival.quantile(0.5) * 1e3 << " ms, p99 "
              << s.inter_arrival.quantile(0.99) * 1e3 << " ms, max " << s.inter_arrival.max() * 1e3 << " ms)\n";
    json j = {{"session", s.id}, {"end", s.end}, {"answered", s.answered}, {"inter_arrival", histogramJson(s.inter_arrival)}};
    if (!s.error.empty()) j["error"] = s.error;
    list.push_back(std::move(j));
  }
  if (o.stats_file.empty()) return;
  std::ofstream out(o.stats_file);
  out << io::toText(json{{"transport", o.transport}, {"encoding", o.encoding}, {"law", o.law}, {"sessions", list}})
      << "\n";
  if (!out) std::cerr << "amsim controller: cannot write --stats " << o.stats_file << "\n";
}

}  // namespace

void addControllerCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "controller", "run a built-in law out of process as the external controller of one or more sessions (exits 0 when they have ended)");
  auto o = std::make_shared<ControllerOptions>();
  cmd->add_option("--transport", o->transport, "websocket or dds")
      ->check(CLI::IsMember({"websocket", "dds"}))
      ->capture_default_str();
  cmd->add_option("--session", o->sessions,
                  "the session id (controller.type = \"external\"); repeat it to drive several sessions, "
                  "each with a law of its own")
      ->required();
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
  cmd->add_option("--stats", o->stats_file,
                  "write each session's end and request inter-arrival times (s) to this file as JSON on exit");
  cmd->callback([o, encoding, fields] {
    if (o->transport == "dds" && (encoding->count() || fields->count()))
      fail(kExitBadInput, "--encoding and --fields are for --transport websocket (DDS carries the whole request as doubles)");
    const control::ControllerGains gains = gainsOf(*o);
    std::vector<DrivenSession> sessions;
    sessions.reserve(o->sessions.size());
    for (const auto& id : o->sessions) {
      if (std::count(o->sessions.begin(), o->sessions.end(), id) > 1)
        fail(kExitBadInput, "--session " + id + " is given twice (a session takes one controller)");
      sessions.emplace_back(id, gains);
    }
    if (o->transport == "dds") runDds(*o, sessions);
    else runWebSocket(*o, sessions);
    report(*o, sessions);
    for (const auto& s : sessions)
      if (!s.error.empty()) throw CLI::RuntimeError(kExitFailed);
  });
}

}  // namespace amsim::cli
