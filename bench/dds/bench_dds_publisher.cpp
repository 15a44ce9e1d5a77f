// DDS publishing benchmark, publisher side: `--sessions` sessions each emitting `--rate`
// samples per second in real time for `--seconds`, through DdsBridge (as the server's
// workers do), to an external reliable subscriber (bench_dds_subscriber). Prints one JSON
// line: samples published and dropped, and the process CPU time per published sample
// (bridge thread, Fast DDS threads and the pacing loop included).
#include "server/dds/dds_bridge.hpp"
#include "server/dds/topics.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <thread>
#include <vector>

namespace {

double cpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  auto seconds = [](const timeval& tv) { return tv.tv_sec + tv.tv_usec * 1e-6; };
  return seconds(usage.ru_utime) + seconds(usage.ru_stime);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"DDS publishing benchmark (publisher)"};
  amsim::dds::DdsOptions options;
  int sessions = 1;
  double rate = 10000;
  double seconds = 5;
  app.add_option("--domain", options.domain);
  app.add_option("--profile", options.profile_file);
  app.add_option("--sessions", sessions);
  app.add_option("--rate", rate, "samples per second per session");
  app.add_option("--seconds", seconds);
  CLI11_PARSE(app, argc, argv);

  auto bridge = amsim::dds::DdsBridge::create(options);
  const auto wait_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  while (bridge->matchedReaders(amsim::dds::kStateTopic) < 1 ||
         bridge->matchedReaders(amsim::dds::kTorqueTopic) < 1) {
    if (std::chrono::steady_clock::now() > wait_deadline) {
      std::cerr << "bench publisher: no subscriber matched\n";
      return 3;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));

  std::vector<amsim::dds::DdsBridge::SessionRef> ids;
  for (int k = 0; k < sessions; ++k) ids.push_back(bridge->openSession("bench-" + std::to_string(k)));
  amsim::sim::Sample sample;
  for (int i = 0; i < 8; ++i) sample.xi[i] = std::sin(i + 0.5);

  const auto per_session = static_cast<std::uint64_t>(std::llround(rate * seconds));
  std::uint64_t published = 0, rejected = 0, next_seq = 0;
  const double cpu_start = cpuSeconds();
  const auto start = std::chrono::steady_clock::now();
  // A 1 ms tick publishes every sample that has come due, as a real-time session's batch.
  for (auto tick = start; next_seq < per_session; tick += std::chrono::milliseconds(1)) {
    std::this_thread::sleep_until(tick);
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const auto due = std::min<std::uint64_t>(per_session, static_cast<std::uint64_t>(elapsed * rate) + 1);
    for (; next_seq < due; ++next_seq) {
      sample.step = next_seq;
      sample.t = static_cast<double>(next_seq) / rate;
      for (const auto& id : ids) {
        if (bridge->publishSample(id, next_seq, sample)) ++published;
        else ++rejected;
      }
    }
  }
  const bool flushed = bridge->flush(std::chrono::seconds(20));
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double cpu = cpuSeconds() - cpu_start;
  std::uint64_t dropped = 0;
  for (const auto& id : ids) dropped += amsim::dds::DdsBridge::counters(*id).dropped;
  nlohmann::json report = {{"sessions", sessions},     {"rate_hz", rate},
                           {"published", published},   {"queue_rejected", rejected},
                           {"dropped", dropped},       {"flushed", flushed},
                           {"wall_s", wall},           {"cpu_s", cpu},
                           {"cpu_us_per_sample", published ? cpu / published * 1e6 : 0.0}};
  std::cout << report.dump() << std::endl;
  return 0;
}
