// Reads each control request, rebuilds the ControlInput a built-in law sees (state,
// reference, nominal M0, C0 xi_dot, G0; all numbers travel as shortest round-trip text, so
// they are the same doubles) and answers with the law's output. Driving a session this
// way gives the same samples as the built-in law: the protocol carries everything a
// model-based law needs.
#include "server/cli/controller_command.hpp"

#include "control/controller.hpp"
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

struct ControllerOptions {
  std::string transport = "websocket";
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
  std::optional<net::ControllerClient> client;
  try {
    client.emplace(o.server, o.session, o.token);
  } catch (const std::exception& e) {
    fail(kExitFailed, e.what());
  }
  std::string reply;
  for (;;) {
    const std::optional<std::string> text = client->read();
    if (!text) fail(kExitFailed, "the server closed the controller socket before session " + o.session + " ended");
    const json message = json::parse(*text, nullptr, false);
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
      fail(kExitFailed, message.at("error").value("message", *text));
    } else if (type == "control_ignored") {
      std::cerr << "amsim controller: command ignored: " << *text << "\n";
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
  cmd->add_option("--set", o->sets, "override a gain: gains.NAME=value (repeatable), e.g. gains.k=60");
  cmd->add_option("--server", o->server, "the server for --transport websocket")->capture_default_str();
  cmd->add_option("--token", o->token, "the server's API token, if it has one");
  cmd->add_option("--dds-domain", o->dds_domain, "the DDS domain for --transport dds")->check(CLI::Range(0, 232));
  cmd->add_option("--dds-profile", o->dds_profile,
                  "Fast DDS XML profile for --transport dds (default: FASTRTPS_DEFAULT_PROFILES_FILE)");
  cmd->callback([o] {
    control::Controller law(gainsOf(*o));
    if (o->transport == "dds") runDds(*o, law);
    else runWebSocket(*o, law);
  });
}

}  // namespace amsim::cli
