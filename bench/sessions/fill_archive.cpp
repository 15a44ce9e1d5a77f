// Fills a data dir's run archive with N synthetic ended runs, as fast as the archive's
// writer takes them (no simulation): the archive a server has after months of use, for
// bench/sessions/bench_sessions_list.mjs. Each run has a brief like a real session's
// (varied controller, scenario name and end state) and a description as large as a real
// one (the paper preset's scenario, per-coordinate metrics), 10 steps, no samples.
//
//   build/bench/bench_fill_archive DIR [N=10000]
#include "server/archive/sqlite_archive.hpp"
#include "server/io/scenario_json.hpp"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s DATA_DIR [RUNS=10000]\n", argv[0]);
    return 2;
  }
  const long runs = argc > 2 ? std::strtol(argv[2], nullptr, 10) : 10000;
  if (runs <= 0) {
    std::fprintf(stderr, "RUNS must be a positive integer\n");
    return 2;
  }
  const char* controllers[] = {"smc", "nftsmc", "anftsmc", "external"};
  const char* end_states[] = {"finished", "finished", "stopped", "diverged"};
  const auto start = std::chrono::steady_clock::now();
  try {
    amsim::archive::SqliteArchive archive({argv[1], amsim::archive::OpenMode::kServer});
    const nlohmann::json scenario = amsim::io::scenarioToJson(amsim::io::presetScenario("paper"));
    nlohmann::json per_coordinate = nlohmann::json::array();
    for (int c = 0; c < 8; ++c) per_coordinate.push_back(0.012345678901234 * (c + 1));
    nlohmann::json metrics;
    for (const char* key : {"rms", "max_abs", "final", "chattering", "peak_u"}) metrics[key] = per_coordinate;
    // Spread over the last `runs` minutes, oldest first, as a server would have created them.
    const double now = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    for (long i = 0; i < runs; ++i) {
      char id[32];
      std::snprintf(id, sizeof id, "fill-%06ld", i);
      nlohmann::json run = {{"id", id},
                            {"state", "running"},
                            {"controller", controllers[i % 4]},
                            {"scenario_name", "study-" + std::to_string(i % 50)},
                            {"mode", "fast"},
                            {"rate", 1.0},
                            {"t", 0.0},
                            {"steps", 0},
                            {"duration", 0.001},
                            {"lateness", nullptr},
                            {"created_at", now - 60.0 * static_cast<double>(runs - i)},
                            {"scenario", scenario},
                            {"metrics", metrics},
                            {"archive", {{"every_steps", 1}}}};
      archive.runStarted(id, run);
      run["state"] = end_states[i % 4];
      run["t"] = 0.001;
      run["steps"] = 10;
      archive.runEnded(id, run);
    }
    archive.flush();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fill_archive: %s\n", e.what());
    return 1;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("archived %ld runs in %.2f s\n", runs, seconds);
  return 0;
}
