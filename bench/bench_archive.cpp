// Archive throughput (Google Benchmark): samples per second from appendSamples to a
// committed SQLite transaction, on the disk that holds the data dir (AMSIM_BENCH_DIR or
// /var/tmp), for one run and for many runs recording at once. The queue is large
// enough that nothing is dropped; a dropped chunk fails the benchmark.
#include "server/archive/sample_codec.hpp"
#include "server/archive/sqlite_archive.hpp"
#include "server/io/scenario_json.hpp"

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using amsim::archive::ArchiveOptions;
using amsim::archive::OpenMode;
using amsim::archive::SqliteArchive;

fs::path benchDir() {
  const char* base = std::getenv("AMSIM_BENCH_DIR");
  fs::path dir = fs::path(base ? base : "/var/tmp") / ("amsim-bench-archive-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

std::vector<amsim::sim::Sample> chunkOf(std::uint64_t first, std::size_t n) {
  std::vector<amsim::sim::Sample> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    out[i].step = first + i;
    out[i].t = static_cast<double>(first + i) * 1e-3;
    out[i].xi.setConstant(0.1 * static_cast<double>(i));
    out[i].u.setConstant(-3.0 * static_cast<double>(i));
  }
  return out;
}

// range(0) runs recording at once, each handing over chunks of range(1) samples.
void BM_ArchiveThroughput(benchmark::State& state) {
  const auto runs = static_cast<int>(state.range(0));
  const auto chunk = static_cast<std::size_t>(state.range(1));
  const fs::path dir = benchDir();
  ArchiveOptions options;
  options.dir = dir;
  options.mode = OpenMode::kServer;
  options.max_queue_samples = 50'000'000;
  std::uint64_t samples = 0;
  {
    SqliteArchive archive(options);
    for (int r = 0; r < runs; ++r)
      archive.runStarted("bench-" + std::to_string(r), {{"id", "bench-" + std::to_string(r)}, {"state", "running"}});
    const auto prepared = chunkOf(1, chunk);
    std::uint64_t step = 1;
    for (auto _ : state) {
      // One second of 1 kHz recording from every run, then wait until it is committed.
      for (std::size_t k = 0; k < 1000 / chunk; ++k) {
        for (int r = 0; r < runs; ++r) {
          auto copy = prepared;
          for (auto& s : copy) s.step += step;
          if (!archive.appendSamples("bench-" + std::to_string(r), std::move(copy)))
            state.SkipWithError("the archive dropped samples");
          samples += chunk;
        }
        step += chunk;
      }
      archive.flush();
    }
    state.counters["db_MiB"] = static_cast<double>(fs::file_size(SqliteArchive::databasePath(dir))) / (1 << 20);
    const auto stats = archive.stats();
    state.counters["batch_p99_ms"] = stats["write_latency"]["p99"].get<double>() * 1e3;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(samples));
  state.SetBytesProcessed(static_cast<std::int64_t>(samples * amsim::archive::kBytesPerSample));
  fs::remove_all(dir);
}
BENCHMARK(BM_ArchiveThroughput)
    ->ArgsProduct({{1, 10, 100}, {500}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(2.0);

// CPU seconds the archive's writer thread ("amsim-archive") has used so far, from
// /proc/self/task/*/stat (utime + stime, in clock ticks).
double writerCpuSeconds() {
  for (const auto& task : fs::directory_iterator("/proc/self/task")) {
    std::ifstream comm(task.path() / "comm");
    std::string name;
    std::getline(comm, name);
    if (name != "amsim-archive") continue;
    std::ifstream stat(task.path() / "stat");
    std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
    std::istringstream rest(text.substr(text.rfind(')') + 2));
    std::string field;
    unsigned long long utime = 0, stime = 0;
    for (int i = 3; i <= 15 && rest >> field; ++i) {
      if (i == 14) utime = std::stoull(field);
      if (i == 15) stime = std::stoull(field);
    }
    return static_cast<double>(utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
  }
  return 0.0;
}

// What real-time sessions hand over with the defaults: range(0) runs recording at 100 Hz,
// each a chunk of 50 samples every 0.5 s (ArchiveFeed's flush interval), each run started
// with a description as large as a real one (the paper preset's scenario). An iteration is
// one second of that; the counter writer_us_per_sample is the writer thread's CPU time
// per sample written (user + system).
void BM_ArchiveRealtimeSessions(benchmark::State& state) {
  const auto runs = static_cast<int>(state.range(0));
  constexpr std::size_t kChunk = 50;
  const fs::path dir = benchDir();
  ArchiveOptions options;
  options.dir = dir;
  options.mode = OpenMode::kServer;
  options.max_queue_samples = 50'000'000;
  std::uint64_t samples = 0;
  double writer_cpu = 0.0;
  {
    SqliteArchive archive(options);
    const nlohmann::json scenario = amsim::io::scenarioToJson(amsim::io::presetScenario("paper"));
    for (int r = 0; r < runs; ++r) {
      const std::string id = "bench-" + std::to_string(r);
      archive.runStarted(id, {{"id", id}, {"state", "running"}, {"scenario", scenario}, {"mode", "realtime"},
                              {"rate", 1.0}, {"controller", "anftsmc"}, {"scenario_name", "paper"},
                              {"created_at", 1.0e9 + r}, {"t", 0.0}, {"steps", 0}});
    }
    archive.flush();
    const auto prepared = chunkOf(0, kChunk);
    std::uint64_t step = 0;
    const double cpu_before = writerCpuSeconds();
    for (auto _ : state) {
      for (int half = 0; half < 2; ++half) {
        for (int r = 0; r < runs; ++r) {
          auto copy = archive.spareChunk();
          copy.assign(prepared.begin(), prepared.end());
          for (auto& s : copy) s.step = (s.step + step) * 100;
          if (!archive.appendSamples("bench-" + std::to_string(r), std::move(copy)))
            state.SkipWithError("the archive refused samples");
          samples += kChunk;
        }
        step += kChunk;
      }
      archive.flush();
    }
    writer_cpu = writerCpuSeconds() - cpu_before;
    state.counters["db_MiB"] = static_cast<double>(fs::file_size(SqliteArchive::databasePath(dir))) / (1 << 20);
    state.counters["describe_KiB"] = static_cast<double>(scenario.dump().size()) / 1024.0;
  }
  state.counters["writer_us_per_sample"] = samples ? writer_cpu * 1e6 / static_cast<double>(samples) : 0.0;
  state.SetItemsProcessed(static_cast<std::int64_t>(samples));
  fs::remove_all(dir);
}
BENCHMARK(BM_ArchiveRealtimeSessions)->Arg(200)->Arg(700)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
