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
#include <optional>
#include <stdexcept>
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
      : id(std::move(session_id)), gains(gains) {}
  std::string id;
  // The law is built at the first request, sized to the vehicle's coordinates as the
  // server sizes the built-in law's (control::gainsForCoordinates: the given or default
  // gains, the last arm joint's carried to further joints).
  control::ControllerGains gains;
  std::optional<control::Controller> law;
  std::string end;    // its final state once it ended ("" while it runs, or if the link failed)
  std::string error;  // why this process stopped driving it, if not because it ended
  std::uint64_t answered = 0;
  // Time between consecutive requests as they reached the law: the controller's own
  // view of the jitter it has to live with.
  engine::LatenessHistogram inter_arrival;
  std::chrono::steady_clock::time_point last_request{};

  // Throws std::runtime_error when the request's coordinate count changes within the run.
  VecN answer(const control::ControlInput& input, double Ts) {
    const auto now = std::chrono::steady_clock::now();
    if (answered > 0) inter_arrival.add(std::chrono::duration<double>(now - last_request).count());
    last_request = now;
    const int coordinates = static_cast<int>(input.xi.size());
    if (!law) law.emplace(control::gainsForCoordinates(gains, coordinates));
    else if (control::gainCoordinates(law->gains()) != coordinates)
      throw std::runtime_error("session " + id + "'s requests went from " +
                               std::to_string(control::gainCoordinates(law->gains())) + " to " +
                               std::to_string(coordinates) + " coordinates");
    ++answered;
    return law->update(input, Ts).tau;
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

// A request vector of N numbers (N = xi's length, the vehicle's 6 + n).
VecN vectorOf(const json& request, const char* key, std::size_t n) {
  const json& a = request.at(key);
  if (!a.is_array() || a.size() != n)
    throw std::runtime_error(std::string("a control request whose ") + key + " has not " + std::to_string(n) +
                             " numbers (xi's length)");
  VecN v(static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) v[static_cast<Eigen::Index>(i)] = a[i].get<double>();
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
  const std::optional<engine::BinaryControlHeader> header = engine::readBinaryRequestHeader(frame);
  if (!header) throw std::runtime_error("a binary request shorter than its header");
  const engine::BinaryControlHeader& h = *header;
  if (h.magic != engine::kRequestMagic ||
      (h.version != engine::kBinaryControlVersion && h.version != engine::kBinaryRequestVersionN))
    throw std::runtime_error("a binary frame that is not a version 1 or 2 control request");
  const int n = h.coordinates;  // 8 for version 1
  if (n < 1 || n > kMaxCoordinates || engine::binaryRequestVersion(n) != h.version)
    throw std::runtime_error("a binary request of " + std::to_string(n) + " coordinates (version " +
                             std::to_string(h.version) + ")");
  if (frame.size() != engine::binaryHeaderSize(h.version) + 8 * static_cast<std::size_t>(h.count) ||
      h.count != engine::requestDoubles(h.mask, n))
    throw std::runtime_error("a binary request whose length does not match its header");
  if ((h.mask & kLawFields) != kLawFields) throw std::runtime_error("a binary request without the fields asked for");
  const auto read = [&](std::uint32_t bit, double* out, int count) {
    const char* p = frame.data() + *engine::requestFieldOffset(h.mask, bit, n);
    for (int i = 0; i < count; ++i) out[i] = engine::le::load<double>(p + 8 * i);
  };
  BinaryRequest r;
  r.link = h.link;
  r.seq = h.seq;
  read(engine::kFieldTs, &r.Ts, 1);
  for (VecN* v : {&r.input.xi, &r.input.xi_dot, &r.input.ref.pos, &r.input.ref.vel, &r.input.ref.acc,
                  &r.input.nominal.C_xidot, &r.input.nominal.G})
    v->resize(n);
  read(engine::kFieldXi, r.input.xi.data(), n);
  read(engine::kFieldXiDot, r.input.xi_dot.data(), n);
  read(engine::kFieldXiRef, r.input.ref.pos.data(), n);
  read(engine::kFieldXiRefDot, r.input.ref.vel.data(), n);
  read(engine::kFieldXiRefDdot, r.input.ref.acc.data(), n);
  // Row-major on the wire.
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor, kMaxCoordinates, kMaxCoordinates> M0(n, n);
  read(engine::kFieldM0, M0.data(), n * n);
  r.input.nominal.M = M0;
  read(engine::kFieldC0Xidot, r.input.nominal.C_xidot.data(), n);
  read(engine::kFieldG0, r.input.nominal.G.data(), n);
  return r;
}

control::ControlInput inputOf(const json& r) {
  const json& xi = r.at("xi");
  if (!xi.is_array() || xi.empty() || xi.size() > static_cast<std::size_t>(kMaxCoordinates))
    throw std::runtime_error("a control request whose xi has not 1 to 20 numbers");
  const std::size_t n = xi.size();
  control::ControlInput in;
  in.xi = vectorOf(r, "xi", n);
  in.xi_dot = vectorOf(r, "xi_dot", n);
  in.ref.pos = vectorOf(r, "xi_ref", n);
  in.ref.vel = vectorOf(r, "xi_ref_dot", n);
  in.ref.acc = vectorOf(r, "xi_ref_ddot", n);
  const json& M = r.at("M0");
  if (!M.is_array() || M.size() != n) throw std::runtime_error("a control request whose M0 has not N rows (N = xi's length)");
  const auto N = static_cast<Eigen::Index>(n);
  in.nominal.M.resize(N, N);
  for (std::size_t i = 0; i < n; ++i) {
    if (!M[i].is_array() || M[i].size() != n)
      throw std::runtime_error("a control request whose M0 row " + std::to_string(i) + " has not N numbers");
    for (std::size_t j = 0; j < n; ++j)
      in.nominal.M(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = M[i][j].get<double>();
  }
  in.nominal.C_xidot = vectorOf(r, "C0_xidot", n);
  in.nominal.G = vectorOf(r, "G0", n);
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
      const auto command = engine::binaryCommandFrame(request.link, request.seq, u.data(), static_cast<int>(u.size()));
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
      for (Eigen::Index i = 0; i < tau.size(); ++i) u.push_back(tau[i]);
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
