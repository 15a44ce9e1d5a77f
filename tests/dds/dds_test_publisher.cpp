// Test driver for DdsBridge in its own process: publishes `--samples` samples for each of
// `--sessions` sessions from concurrent threads (one per session, as simulation workers
// would), plus a "running" and a "finished" event per session, and writes what it published
// as JSON lines to `--expect` so a test can compare what other processes received.
// It waits for `--readers` matched readers on every sample topic before publishing, then
// stays up (transient-local events remain readable by late joiners) until SIGTERM/SIGINT,
// and exits 0 only if every sample was written and no drop was counted.
#include "server/dds/convert.hpp"
#include "server/dds/dds_bridge.hpp"
#include "server/dds/topics.hpp"

#include <CLI/CLI.hpp>

#include <csignal>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <thread>
#include <vector>

namespace {

volatile std::sig_atomic_t g_stop = 0;
void onSignal(int) { g_stop = 1; }

// A sample whose every field differs between sessions, steps and coordinates and is not a
// round decimal, so a reordered or mis-mapped field cannot go unnoticed.
amsim::sim::Sample makeSample(int session, std::uint64_t step) {
  amsim::sim::Sample s;
  s.step = step;
  s.t = static_cast<double>(step) * 1e-4;
  // Sized explicitly (a no-op for fixed 8-vectors), so this also holds for vectors sized at
  // run time.
  for (auto* v : {&s.xi, &s.xi_dot, &s.xi_ref, &s.e, &s.u, &s.f_hat, &s.f, &s.s}) v->resize(8);
  for (int i = 0; i < 8; ++i) {
    const double base = std::sin(0.37 * static_cast<double>(step) + 1.3 * i + 0.11 * session);
    s.xi[i] = base;
    s.xi_dot[i] = base * 2.5 + i;
    s.xi_ref[i] = -base / 3.0;
    s.e[i] = s.xi[i] - s.xi_ref[i];
    s.u[i] = 10.0 * base + session;
    s.f_hat[i] = std::cos(base);
    s.f[i] = base * base;
    s.s[i] = base - 0.5;
  }
  s.c_hat = amsim::Vec3(session + 0.25, static_cast<double>(step), -1.0 / 7.0);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"DdsBridge test publisher"};
  amsim::dds::DdsOptions options;
  int sessions = 3;
  std::uint64_t samples = 1000;
  int readers = 1;
  int torque_readers = -1;  // -1: as many as --readers
  int ros2_readers = 0;
  double wait_s = 15;
  std::string expect_path;
  app.add_option("--domain", options.domain);
  app.add_option("--profile", options.profile_file);
  app.add_flag("--ros2", options.ros2_mirror);
  app.add_option("--sessions", sessions);
  app.add_option("--samples", samples);
  app.add_option("--readers", readers, "readers to wait for on each sample topic");
  app.add_option("--torque-readers", torque_readers, "readers to wait for on amsim/torque");
  app.add_option("--ros2-readers", ros2_readers, "readers to wait for on each mirror topic");
  app.add_option("--wait", wait_s, "seconds to wait for the readers");
  app.add_option("--expect", expect_path, "write the published samples here (JSON lines)");
  CLI11_PARSE(app, argc, argv);

  std::signal(SIGTERM, onSignal);
  std::signal(SIGINT, onSignal);
  auto bridge = amsim::dds::DdsBridge::create(options);
  if (!bridge->note().empty()) std::cerr << bridge->note() << "\n";

  std::vector<std::pair<std::string, int>> topics = {{amsim::dds::kStateTopic, readers},
                                                      {amsim::dds::kTorqueTopic, torque_readers < 0 ? readers : torque_readers}};
  if (options.ros2_mirror) {
    topics.emplace_back(amsim::dds::kRos2StateTopic, ros2_readers);
    topics.emplace_back(amsim::dds::kRos2TorqueTopic, ros2_readers);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s);
  for (const auto& [topic, wanted] : topics) {
    while (bridge->matchedReaders(topic) < wanted) {
      if (std::chrono::steady_clock::now() > deadline || g_stop) {
        std::cerr << "publisher: only " << bridge->matchedReaders(topic) << " of " << wanted
                  << " readers matched on " << topic << "\n";
        return 3;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  std::cerr << "publisher: readers matched\n";

  auto sessionId = [](int k) { return "test-" + std::to_string(k); };
  std::vector<amsim::dds::DdsBridge::SessionRef> traffic;
  for (int k = 0; k < sessions; ++k) traffic.push_back(bridge->openSession(sessionId(k)));
  std::vector<std::thread> workers;
  for (int k = 0; k < sessions; ++k) {
    workers.emplace_back([&, k] {
      const std::string id = sessionId(k);
      const auto& session = traffic[static_cast<std::size_t>(k)];
      bridge->publishEvent(session, {id, 0, 0.0, "running", "anftsmc", "created", ""});
      for (std::uint64_t step = 0; step < samples; ++step) {
        // Retrying is this driver's choice; the bridge itself never blocks the caller.
        while (!bridge->publishSample(session, step, makeSample(k, step))) {
          std::this_thread::sleep_for(std::chrono::microseconds(100));
        }
        if (step % 64 == 63) std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
      bridge->publishEvent(session, {id, 1, samples * 1e-4, "finished", "anftsmc", "",
                            R"({"rms":{"x":0.125}})"});
    });
  }
  for (auto& w : workers) w.join();
  // Generous: on a loaded 2-core machine the readers can take many seconds to acknowledge
  // 12,000 samples; the readers' own checks are what prove delivery.
  const bool flushed = bridge->flush(std::chrono::seconds(60));

  if (!expect_path.empty()) {
    std::ofstream out(expect_path);
    for (int k = 0; k < sessions; ++k) {
      for (std::uint64_t step = 0; step < samples; ++step) {
        const auto s = makeSample(k, step);
        nlohmann::ordered_json line = {{"session_id", sessionId(k)}, {"seq", step}, {"t", s.t}};
        const std::pair<const char*, const decltype(s.xi)*> fields[] = {
            {"xi", &s.xi}, {"xi_dot", &s.xi_dot}, {"xi_ref", &s.xi_ref}, {"e", &s.e},
            {"u", &s.u},   {"f_hat", &s.f_hat},   {"f", &s.f},           {"s", &s.s}};
        for (const auto& [name, v] : fields) line[name] = std::vector<double>(v->data(), v->data() + v->size());
        line["c_hat"] = std::vector<double>(s.c_hat.data(), s.c_hat.data() + 3);
        out << line.dump() << "\n";
      }
    }
  }

  int failures = flushed ? 0 : 1;
  if (!flushed) std::cerr << "publisher: readers did not acknowledge everything in 60 s\n";
  // A topic nobody reads is not written: its samples count as unmatched instead.
  const std::uint64_t want_state = readers > 0 ? samples : 0;
  const std::uint64_t want_torque = (torque_readers < 0 ? readers : torque_readers) > 0 ? samples : 0;
  const std::uint64_t want_unmatched = (samples - want_state) + (samples - want_torque);
  for (int k = 0; k < sessions; ++k) {
    const auto c = amsim::dds::DdsBridge::counters(*traffic[static_cast<std::size_t>(k)]);
    std::cerr << "publisher: " << sessionId(k) << " state=" << c.state << " torque=" << c.torque
              << " events=" << c.events << " dropped=" << c.dropped << " unmatched=" << c.unmatched << "\n";
    if (c.state != want_state || c.torque != want_torque || c.unmatched != want_unmatched || c.events != 2 ||
        c.dropped != 0)
      ++failures;
  }
  std::cerr << "publisher: done\n";
  while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  bridge.reset();  // the teardown under test
  std::cerr << "publisher: stopped\n";
  return failures == 0 ? 0 : 1;
}
