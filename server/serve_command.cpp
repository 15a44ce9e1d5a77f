#include "server/serve_command.hpp"

#include "server/archive/sqlite_archive.hpp"
#include "server/engine/archive_backfill.hpp"
#include "server/engine/session_manager.hpp"
#include "server/log/log.hpp"
#include "server/net/http_server.hpp"
#include "server/net/router.hpp"
#include "server/net/static_files.hpp"
#include "server/sys/realtime_scheduling.hpp"

#ifdef AMSIM_HAVE_DDS
#include "server/dds/dds_bridge.hpp"
#endif

#include <csignal>
#include <cstdlib>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <pthread.h>
#include <string>

namespace amsim::server {

namespace {

struct ServeOptions {
  std::string listen = "127.0.0.1:8080";
  std::string foxglove_listen;  // empty: Foxglove only on /foxglove of --listen
  int workers = 0;
  int io_threads = 2;
  std::size_t max_sessions = 1000;
  std::size_t max_studies = 100;
  std::uint64_t max_study_runs = 100000;
  std::string web_root;
  std::string token;
  std::vector<std::string> allowed_origins;
  std::size_t max_body = 1 << 20;
  std::size_t max_message = 1 << 20;
  double read_timeout = 30.0;
  double stall_timeout = 10.0;
  std::size_t client_queue = 256;
  double max_duration = 0.0;
  std::size_t history_samples = 10000;
  double history_hz = 100.0;
  double stream_hz = 30.0;
  double dds_hz = 100.0;
  double tick_ms = 1.0;
  int realtime_priority = 0;
  std::optional<double> spin_us;
  double wake_hold_us = 100.0;
  int dds_domain = 0;
  std::string dds_profile;
  bool no_dds = false;
  bool dds_ros2 = false;
  std::string dds_topics = "both";  // v1 | v2 | both (docs/dds.md, "Versions")
  std::string data_dir = "data";
  bool no_archive = false;
  double archive_hz = 100.0;
  // Bounded by default: a server left running for months must not fill its disk.
  double archive_max_mb = 2048.0;
  std::size_t archive_queue = 262144;
  std::string log_level = "info";
  std::string log_format = "text";
};

// Spin before a due batch with --realtime-priority: longer than this machine's usual
// wake-up latency (p50 27-78 us), short enough to cost under 5 % of a core at 1 kHz.
constexpr double kDefaultRealtimeSpinUs = 50.0;

[[noreturn]] void failInput(const std::string& message) {
  log::shutdown();
  std::cerr << "amsim serve: " << message << "\n";
  throw CLI::RuntimeError(2);
}

#ifdef AMSIM_HAVE_DDS
nlohmann::json countersJson(const dds::DdsBridge::Counters& c) {
  return {{"state", c.state},     {"torque", c.torque},       {"events", c.events},
          {"dropped", c.dropped}, {"unmatched", c.unmatched}, {"pending", c.pending}};
}

// One session's handle on the DDS bridge.
class DdsSession final : public engine::BusSession {
 public:
  DdsSession(dds::DdsBridge& bridge, const std::string& id, dds::VehicleDescription vehicle)
      : bridge_(bridge), traffic_(bridge.openSession(id, std::move(vehicle))) {}
  // The session is dropped from the server: its last events go from the bus too.
  ~DdsSession() override {
    end();
    bridge_.forgetSession(traffic_);
  }
  bool publishSample(std::uint64_t seq, const sim::Sample& s) override {
    return bridge_.publishSample(traffic_, seq, s);
  }
  bool publishEvent(const engine::SessionEventInfo& e) override {
    return bridge_.publishEvent(traffic_, {e.session_id, e.seq, e.t, e.state, e.controller, e.message, e.metrics_json});
  }
  void end() override {
    if (ended_.exchange(true)) return;
    bridge_.endSession(traffic_);
  }
  nlohmann::json counters() const override { return countersJson(dds::DdsBridge::counters(*traffic_)); }
  bool drained() const override { return dds::DdsBridge::counters(*traffic_).pending == 0; }

 private:
  dds::DdsBridge& bridge_;
  const dds::DdsBridge::SessionRef traffic_;
  std::atomic<bool> ended_{false};
};

// The DDS bridge seen through the engine's publisher interface.
class DdsPublisher final : public engine::ExternalPublisher {
 public:
  explicit DdsPublisher(std::unique_ptr<dds::DdsBridge> bridge) : bridge_(std::move(bridge)) {}
  std::unique_ptr<engine::BusSession> openSession(const std::string& id, const std::vector<std::string>& names,
                                                  const std::vector<std::string>& units) override {
    return std::make_unique<DdsSession>(*bridge_, id, dds::VehicleDescription{names, units});
  }
  nlohmann::json totals() const override { return countersJson(bridge_->totals()); }
  bool publishControlRequest(const std::string& id, std::uint64_t seq, double t, double Ts,
                             const control::ControlInput& request) override {
    return bridge_->publishControlRequest(id, seq, t, Ts, request);
  }
  bool controllerMatched() const override { return bridge_->controllerMatched(); }

  // Commands read from DDS go to the sessions; detach before the manager goes away.
  void attach(engine::SessionManager& sessions) {
    bridge_->setControlHandler(
        {[&sessions](const std::string& id, std::uint64_t seq, const double* u, std::size_t n) {
           sessions.busControlCommand(id, seq, u, n);
         },
         [&sessions](bool matched, bool joined) { sessions.busControllersChanged(matched, joined); }});
  }
  void detach() { bridge_->setControlHandler({}); }

 private:
  std::unique_ptr<dds::DdsBridge> bridge_;
};
#endif

void serve(const ServeOptions& o) {
  try {
    log::configure(log::parseLevel(o.log_level), log::parseFormat(o.log_format));
  } catch (const std::invalid_argument& e) {
    std::cerr << "amsim serve: --log-level/--log-format: " << e.what() << "\n";
    throw CLI::RuntimeError(2);
  }
  // HOST:PORT ([v6]:PORT) of a listen option.
  auto hostPort = [](const std::string& option, const std::string& value, std::string& host, unsigned short& port) {
    const auto colon = value.rfind(':');
    if (colon == std::string::npos) failInput(option + " must be HOST:PORT, got '" + value + "'");
    host = value.substr(0, colon);
    if (host.size() > 2 && host.front() == '[') host = host.substr(1, host.size() - 2);
    try {
      const int p = std::stoi(value.substr(colon + 1));
      if (p < 0 || p > 65535) throw std::out_of_range("port");
      port = static_cast<unsigned short>(p);
    } catch (const std::exception&) {
      failInput(option + " port must be 0-65535, got '" + value.substr(colon + 1) + "'");
    }
  };
  net::ServerConfig net_config;
  hostPort("--listen", o.listen, net_config.host, net_config.port);
  if (!o.foxglove_listen.empty()) {
    net_config.foxglove_listen = true;
    hostPort("--foxglove-listen", o.foxglove_listen, net_config.foxglove_host, net_config.foxglove_port);
  }
  net_config.io_threads = o.io_threads;
  net_config.max_body = o.max_body;
  net_config.max_ws_message = o.max_message;
  net_config.read_timeout = std::chrono::milliseconds(static_cast<long>(o.read_timeout * 1000));
  net_config.stall_timeout = std::chrono::milliseconds(static_cast<long>(o.stall_timeout * 1000));
  net_config.client_queue = o.client_queue;

  engine::EngineConfig engine_config;
  engine_config.max_sessions = o.max_sessions;
  engine_config.studies.max_studies = o.max_studies;
  engine_config.studies.max_runs = o.max_study_runs;
  engine_config.defaults.stream_hz = o.stream_hz;
  engine_config.defaults.dds_hz = o.dds_hz;
  engine_config.defaults.history_hz = o.history_hz;
  engine_config.defaults.archive_hz = o.archive_hz;
  engine_config.defaults.max_duration = o.max_duration;
  engine_config.limits.history_capacity = o.history_samples;
  engine_config.limits.tick = o.tick_ms * 1e-3;
  engine_config.pool.workers = o.workers;
  if (o.realtime_priority > 0) {
    // Asked for: refused by the system, it is an error rather than a run that silently
    // measures the normal policy.
    const std::string refused = sys::fifoSchedulingRefusal(o.realtime_priority);
    if (!refused.empty()) failInput("--realtime-priority " + std::to_string(o.realtime_priority) + ": " + refused);
  }
  engine_config.pool.fifo_priority = o.realtime_priority;
  net_config.fifo_priority = o.realtime_priority;
  const double spin_us = o.spin_us.value_or(o.realtime_priority > 0 ? kDefaultRealtimeSpinUs : 0.0);
  engine_config.pool.spin = std::chrono::microseconds(static_cast<long>(spin_us));
  engine_config.pool.wake_hold = std::chrono::microseconds(static_cast<long>(o.wake_hold_us));

  // SIGINT/SIGTERM are taken by sigwait below; block them before any thread starts so
  // every thread inherits the mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  std::unique_ptr<engine::ExternalPublisher> publisher;
#ifdef AMSIM_HAVE_DDS
  DdsPublisher* dds_publisher = nullptr;
  if (!o.no_dds) {
    try {
      dds::DdsOptions options;
      options.domain = o.dds_domain;
      options.profile_file = o.dds_profile;
      options.ros2_mirror = o.dds_ros2;
      // Checked when parsed (IsMember below), so it always maps.
      options.topics = dds::parseTopicVersions(o.dds_topics).value_or(dds::TopicVersions::kBoth);
      auto bridge = dds::DdsBridge::create(options);
      if (!bridge->note().empty()) log::warn("dds_note", {{"note", bridge->note()}});
      log::info("dds_started", {{"domain", o.dds_domain},
                                {"profile", o.dds_profile},
                                {"ros2", o.dds_ros2},
                                {"topics", dds::topicVersionsName(options.topics)}});
      auto adapter = std::make_unique<DdsPublisher>(std::move(bridge));
      dds_publisher = adapter.get();
      publisher = std::move(adapter);
    } catch (const std::exception& e) {
      failInput(std::string("cannot start DDS (use --no-dds to run without it): ") + e.what());
    }
  }
#else
  if (!o.no_dds) log::warn("dds_unavailable", {{"note", "built without DDS; not publishing"}});
#endif

  // The archive opens before any session exists and closes after the last one ended, so
  // shutdown writes every run's final state and samples.
  std::unique_ptr<archive::SqliteArchive> store;
  if (!o.no_archive) {
    try {
      archive::ArchiveOptions a;
      a.dir = o.data_dir;
      a.max_queue_samples = o.archive_queue;
      // Tests only (tests/archive): a queue below --archive-queue's minimum, so that an
      // overload makes gaps on any machine, however fast its disk.
      if (const char* cap = std::getenv("AMSIM_TEST_ARCHIVE_QUEUE_SAMPLES")) {
        char* end = nullptr;
        const unsigned long n = std::strtoul(cap, &end, 10);
        if (end == cap || *end != '\0' || n == 0)
          failInput(std::string("AMSIM_TEST_ARCHIVE_QUEUE_SAMPLES must be a positive integer, got '") + cap + "'");
        a.max_queue_samples = n;
      }
      a.max_bytes = static_cast<std::uint64_t>(o.archive_max_mb * 1024.0 * 1024.0);
      store = std::make_unique<archive::SqliteArchive>(a);
    } catch (const std::exception& e) {
      failInput(std::string(e.what()));
    }
    log::info("archive_opened", {{"dir", o.data_dir},
                                 {"interrupted_runs", store->interruptedAtOpen()},
                                 {"max_mb", o.archive_max_mb}});
  }

  {
    engine::SessionManager sessions(engine_config, publisher.get(), store.get());
    // Fills archived runs' gaps once they have ended (stopped before the archive closes;
    // gaps left open are filled at the next start). AMSIM_ARCHIVE_BACKFILL=off is for tests.
    std::optional<engine::ArchiveBackfill> backfill;
    const char* backfill_env = std::getenv("AMSIM_ARCHIVE_BACKFILL");
    if (store && !(backfill_env && std::string(backfill_env) == "off")) backfill.emplace(*store, engine_config.defaults);
#ifdef AMSIM_HAVE_DDS
    // Detached (also when start() throws) before the manager goes: no DDS command reaches it after.
    struct DetachDds {
      DdsPublisher* publisher;
      ~DetachDds() { if (publisher) publisher->detach(); }
    } detach_dds{dds_publisher};
    if (dds_publisher) dds_publisher->attach(sessions);
#endif
    net::StaticFiles files(o.web_root.empty() ? net::StaticFiles::defaultRoot() : std::filesystem::path(o.web_root));
    net::Router router(sessions, {o.token, o.allowed_origins}, files);
    net::HttpServer server(net_config, router, sessions);
    try {
      server.start();
    } catch (const std::exception& e) {
      failInput(e.what());
    }
    std::cout << "listening on " << net_config.host << ":" << server.port() << std::endl;
    if (net_config.foxglove_listen)
      std::cout << "foxglove on " << net_config.foxglove_host << ":" << server.foxglovePort() << std::endl;
    log::info("listening", {{"host", net_config.host},
                            {"port", server.port()},
                            {"dashboard", files.root().string()},
                            {"token", !o.token.empty()},
                            {"archive", o.no_archive ? std::string("off") : o.data_dir},
                            {"scheduling", o.realtime_priority > 0 ? "fifo" : "normal"},
                            {"realtime_priority", o.realtime_priority},
                            {"spin_us", spin_us},
                            {"wake_hold_us", o.wake_hold_us}});

    int received = 0;
    sigwait(&signals, &received);
    log::info("shutting_down", {{"signal", received == SIGINT ? "SIGINT" : "SIGTERM"}});
    sessions.shutdown();  // sessions stopped; subscribers get their final events
    server.stop();        // close frames, sockets closed, I/O threads joined
  }
  if (store) {
    store->flush();
    const auto stats = store->stats();
    store.reset();  // every queued record written
    log::info("archive_closed", {{"samples_written", stats["samples_written"]},
                                 {"samples_dropped", stats["samples_dropped"]},
                                 {"errors", stats["errors"]}});
  }
  publisher.reset();  // DDS torn down after the last session
  log::info("stopped");
  log::shutdown();
}

}  // namespace

void addServeCommand(CLI::App& app) {
  auto o = std::make_shared<ServeOptions>();
  CLI::App* cmd = app.add_subcommand("serve", "run the simulation server (HTTP JSON API, WebSocket, dashboard, DDS)");
  // scripts/serve passes defaults first; a later --listen or --web-root wins.
  cmd->add_option("--listen", o->listen, "HOST:PORT to bind (port 0 = any free port)")
      ->capture_default_str()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  cmd->add_option("--foxglove-listen", o->foxglove_listen,
                  "HOST:PORT of a second listener for the Foxglove WebSocket only (Foxglove's default port is 8765)");
  cmd->add_option("--workers", o->workers, "simulation worker threads (0 = one per core)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--io-threads", o->io_threads, "network I/O threads")->check(CLI::Range(1, 64))->capture_default_str();
  cmd->add_option("--max-studies", o->max_studies, "studies kept in memory (the oldest ended one is evicted; it stays archived)")
      ->check(CLI::Range(1, 1000000))->capture_default_str();
  cmd->add_option("--max-study-runs", o->max_study_runs, "runs one study may have")
      ->check(CLI::PositiveNumber)->capture_default_str();
  cmd->add_option("--max-sessions", o->max_sessions, "sessions kept at once (the oldest ended one is evicted)")
      ->check(CLI::Range(1, 1000000))->capture_default_str();
  cmd->add_option("--web-root", o->web_root, "directory of the dashboard (default: the repository's web/)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  cmd->add_option("--token", o->token, "require this token on every API and WebSocket request");
  cmd->add_option("--allow-origin", o->allowed_origins, "extra Origin allowed to use the API (repeatable; * = any)");
  cmd->add_option("--max-body", o->max_body, "bytes of an HTTP request body")->check(CLI::Range(1024, 1 << 30))->capture_default_str();
  cmd->add_option("--max-message", o->max_message, "bytes of a WebSocket message")->check(CLI::Range(1024, 1 << 30))->capture_default_str();
  cmd->add_option("--read-timeout", o->read_timeout, "s to receive a whole HTTP request")->check(CLI::Range(0.1, 3600.0))->capture_default_str();
  cmd->add_option("--stall-timeout", o->stall_timeout, "s a WebSocket client may stop reading before it is disconnected")
      ->check(CLI::Range(0.1, 3600.0))->capture_default_str();
  cmd->add_option("--client-queue", o->client_queue, "telemetry frames queued per WebSocket client before the oldest are dropped")
      ->check(CLI::Range(1, 1000000))->capture_default_str();
  cmd->add_option("--max-duration", o->max_duration, "longest scenario duration in s (0 = no limit, open-ended runs allowed)")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  cmd->add_option("--history-samples", o->history_samples, "samples retained per session for GET /samples")
      ->check(CLI::Range(0, 10000000))->capture_default_str();
  cmd->add_option("--history-hz", o->history_hz, "default recorded samples per sim second")->check(CLI::PositiveNumber)->capture_default_str();
  cmd->add_option("--stream-hz", o->stream_hz, "default telemetry rate of a session")->check(CLI::PositiveNumber)->capture_default_str();
  cmd->add_option("--dds-hz", o->dds_hz, "default DDS sample rate of a session (0 = every step)")->check(CLI::NonNegativeNumber)->capture_default_str();
  cmd->add_option("--tick-ms", o->tick_ms, "wall ms between a real-time session's batches (at least)")->check(CLI::Range(0.05, 1000.0))->capture_default_str();
  cmd->add_option("--realtime-priority", o->realtime_priority,
                  "run the simulation workers and I/O threads under SCHED_FIFO at this priority, 1-99 "
                  "(0 = the normal policy; needs root, CAP_SYS_NICE or RLIMIT_RTPRIO)")
      ->check(CLI::Range(0, 99))
      ->capture_default_str();
  cmd->add_option("--spin-us", o->spin_us,
                  "us before a real-time batch is due that an idle worker stops sleeping and watches the clock "
                  "(default: " + std::to_string(static_cast<int>(kDefaultRealtimeSpinUs)) +
                      " with --realtime-priority, else 0)")
      ->check(CLI::Range(0.0, 1000.0));
  cmd->add_option("--wake-hold-us", o->wake_hold_us,
                  "us a worker running a tick's real-time sessions holds back the wakes of the I/O and DDS "
                  "threads their frames go to, so each wakes once for many sessions (0 = wake at every push)")
      ->check(CLI::Range(0.0, 1000.0))
      ->capture_default_str();
  cmd->add_option("--dds-domain", o->dds_domain, "DDS domain id")->check(CLI::Range(0, 232))->capture_default_str();
  cmd->add_option("--dds-profile", o->dds_profile, "Fast DDS XML profile file")->check(CLI::ExistingFile);
  cmd->add_flag("--no-dds", o->no_dds, "do not publish on DDS");
  cmd->add_flag("--dds-ros2", o->dds_ros2, "also publish the ROS 2 mirror topics (rt/amsim/...)");
  cmd->add_option("--dds-topics", o->dds_topics,
                  "DDS topic versions: v1 (amsim/state, ...: 8-coordinate sessions only), v2 (amsim/v2/...: "
                  "every session, with amsim/v2/vehicle) or both")
      ->check(CLI::IsMember({"v1", "v2", "both"}))
      ->capture_default_str();
  cmd->add_option("--data-dir", o->data_dir, "directory of the run archive (SQLite; created if missing)")
      ->capture_default_str()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  cmd->add_flag("--no-archive", o->no_archive, "keep runs in memory only");
  cmd->add_option("--archive-hz", o->archive_hz, "default archived samples per sim second of a session (0 = every step)")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  cmd->add_option("--archive-max-mb", o->archive_max_mb,
                  "archive size limit in MiB: beyond it the oldest ended runs are deleted (0 = no limit)")
      ->check(CLI::NonNegativeNumber)->capture_default_str();
  cmd->add_option("--archive-queue", o->archive_queue, "samples queued for the archive before new ones are dropped")
      ->check(CLI::Range(1024, 100000000))->capture_default_str();
  cmd->add_option("--log-level", o->log_level, "debug, info, warn, error or off")->capture_default_str();
  cmd->add_option("--log-format", o->log_format, "text or json (one JSON object per line)")->capture_default_str();
  cmd->callback([o] { serve(*o); });
}

}  // namespace amsim::server
