// libFuzzer entry: the first byte picks a parser, the rest is its input.
//   0: an HTTP request through the router: "METHOD TARGET\nBODY" (method from a fixed set)
//   1: an /api/ws control message
//   2: a scenario document (io::scenarioFromJson)
//   3: a POST /api/sessions body (engine::parseSessionSpec)
//   4: a binary control command (engine::readBinaryCommand, and /api/ws's binary path)
//   5: a JSON control command: wherever net::scanControlCommand accepts, the full parse
//      must read the same seq and the same doubles (it aborts otherwise)
//   6: a request field list (?fields=..., engine::requestFieldMaskFromList)
//   7: the query of a controller socket upgrade (?encoding=&fields=, Router::resolveUpgrade)
// Every input must come back as a response (never a crash, hang, leak or UB); 5xx answers
// abort, since they mean an exception escaped validation.
#include "server/archive/sqlite_archive.hpp"
#include "server/engine/binary_control_frame.hpp"
#include "server/engine/client_channel.hpp"
#include "server/engine/control_request_format.hpp"
#include "server/engine/run_options.hpp"
#include "server/engine/session_manager.hpp"
#include "server/io/scenario_json.hpp"
#include "server/net/control_command_scan.hpp"
#include "server/net/control_protocol.hpp"
#include "server/net/json_body.hpp"
#include "server/net/router.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <string>

using namespace amsim;

namespace {

struct Fixture {
  Fixture() {
    engine::EngineConfig config;
    config.max_sessions = 4;
    config.pool.workers = 1;
    config.defaults.max_duration = 0.05;  // sessions the fuzzer starts end quickly
    // A real archive, so that archived runs, replay and export are fuzzed too.
    // In the working directory (run_fuzz.sh runs in the build dir and removes it after).
    char dir[] = "amsim-fuzz-archive-XXXXXX";
    archive::ArchiveOptions options;
    options.dir = ::mkdtemp(dir);
    archive = std::make_unique<archive::SqliteArchive>(options);
    sessions = std::make_unique<engine::SessionManager>(config, nullptr, archive.get());
    router = std::make_unique<net::Router>(*sessions, net::AccessConfig{}, net::StaticFiles("/nonexistent"));
    channel = std::make_shared<engine::ClientChannel>(16, sessions->telemetry(), nullptr);
    control = std::make_unique<net::ControlProtocol>(*sessions, channel);
  }
  std::unique_ptr<archive::SqliteArchive> archive;
  std::unique_ptr<engine::SessionManager> sessions;
  std::unique_ptr<net::Router> router;
  std::shared_ptr<engine::ClientChannel> channel;
  std::unique_ptr<net::ControlProtocol> control;
};

Fixture& fixture() {
  static Fixture* f = new Fixture();  // never destroyed: workers may still run at exit
  return *f;
}

void checkNot5xx(const std::string& reply, const std::string& what) {
  if (reply.find("\"internal_error\"") != std::string::npos) {
    std::fprintf(stderr, "%s answered internal_error: %s\n", what.c_str(), reply.c_str());
    std::abort();
  }
}

// An accepted scenario's step counts must stand for its durations: a count that overflowed
// (a double too large for the integer it becomes) would run forever or not at all.
void checkStepCounts(const sim::Scenario& s) {
  const bool total_ok = !std::isfinite(s.duration) ||
                        static_cast<double>(s.totalSteps()) == std::round(s.duration / s.dt);
  const bool control_ok = !(s.controller.sample_period > 0.0) ||
                          static_cast<double>(s.stepsPerControl()) == std::round(s.controller.sample_period / s.dt);
  if (!total_ok || !control_ok) {
    std::fprintf(stderr, "step counts overflow: duration %.17g, sample_period %.17g, dt %.17g -> %llu, %d\n",
                 s.duration, s.controller.sample_period, s.dt, static_cast<unsigned long long>(s.totalSteps()),
                 s.stepsPerControl());
    std::abort();
  }
}

// The scan is a shortcut, never a second opinion: what it accepts, the full parse reads as
// the same command, bit for bit.
void checkScanAgrees(const std::string& text) {
  const auto scanned = net::scanControlCommand(text);
  if (!scanned) return;
  auto disagree = [&](const char* what) {
    std::fprintf(stderr, "scanControlCommand accepted what the full parse reads otherwise (%s): %s\n", what,
                 text.c_str());
    std::abort();
  };
  nlohmann::json dom;
  try {
    dom = net::parseJsonBody(text);
  } catch (const Error&) {
    disagree("refused");
  }
  if (!dom.is_object() || dom.size() != 3 || dom.value("op", "") != "control") disagree("op");
  if (!dom["seq"].is_number_unsigned() || dom["seq"].get<std::uint64_t>() != scanned->seq) disagree("seq");
  const nlohmann::json& u = dom["u"];
  if (!u.is_array() || u.size() != static_cast<std::size_t>(scanned->count)) disagree("u");
  for (int i = 0; i < scanned->count; ++i) {
    const double full = u[i].is_number() ? u[i].get<double>() : std::numeric_limits<double>::quiet_NaN();
    if (std::memcmp(&full, &scanned->u[i], sizeof full) != 0) disagree("u element");  // bit for bit
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  Fixture& f = fixture();
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  switch (data[0] % 8) {
    case 0: {
      static const char* methods[] = {"GET", "POST", "PATCH", "PUT", "DELETE", "HEAD"};
      net::HttpRequest req;
      req.method = methods[(size > 1 ? data[1] : 0) % 6];
      const auto nl = text.find('\n');
      req.target = text.substr(0, nl);
      if (req.target.empty() || req.target[0] != '/') req.target = "/api/" + req.target;
      if (nl != std::string::npos) req.body = text.substr(nl + 1);
      const net::HttpResponse r = f.router->handle(req);
      if (r.status >= 500) {
        std::fprintf(stderr, "%s %s -> %d %s\n", req.method.c_str(), req.target.c_str(), r.status, r.body.c_str());
        std::abort();
      }
      break;
    }
    case 1:
      checkNot5xx(f.control->handle(text), "control message");
      while (f.channel->pop()) {
      }
      break;
    case 2:
      try {
        checkStepCounts(io::scenarioFromJson(net::parseJsonBody(text)));
      } catch (const Error&) {
      }
      break;
    case 3:
      try {
        checkStepCounts(*engine::parseSessionSpec(net::parseJsonBody(text), engine::ServerDefaults{}).scenario);
      } catch (const Error&) {
      }
      break;
    case 4:
      try {
        engine::readBinaryCommand(text);
      } catch (const Error&) {
      }
      if (auto reply = f.control->handleBinary(text)) checkNot5xx(*reply, "binary control command");
      break;
    case 5:
      checkScanAgrees(text);
      break;
    case 6:
      try {
        engine::requestFieldMaskFromList(text, "fields");
      } catch (const Error&) {
      }
      break;
    case 7: {
      net::HttpRequest req;
      req.method = "GET";
      req.target = "/api/sessions/x/control?" + text;
      const auto resolved = f.router->resolveUpgrade(req);
      if (const auto* r = std::get_if<net::HttpResponse>(&resolved); r && r->status >= 500) {
        std::fprintf(stderr, "upgrade %s -> %d %s\n", req.target.c_str(), r->status, r->body.c_str());
        std::abort();
      }
      break;
    }
  }
  return 0;
}
