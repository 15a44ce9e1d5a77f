// Fills an archived run's gaps (samples the archive's queue had no room for while the run
// recorded, run_archive.hpp SampleGap) once the run has ended: the run is re-simulated from
// its stored scenario and command log (and, for an external controller, its applied-
// control log), exactly as a replay would run it, and the samples of each gap are stored.
// Before anything is written, the re-simulated samples at the gap's edges must equal the
// stored neighbours bit for bit (and for a gap at the end of a run, the run's final step
// and time must be reached exactly); otherwise the gap is refused, with the reason, and
// the run stays "incomplete".
//
// One thread of its own at the background priority; it polls the archive, so runs left
// with gaps by an earlier process (a crash, a shutdown before the backfill) are filled
// after a restart too.
#pragma once

#include "server/engine/run_archive.hpp"
#include "server/engine/run_options.hpp"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <thread>

namespace amsim::engine {

struct BackfillResult {
  std::uint64_t gaps_filled = 0, samples_filled = 0, gaps_refused = 0;
};

// Re-simulates one archived run and fills (or refuses) its open gaps through the
// archive. Returns what it did; throws nothing (a problem refuses the gaps, saying why).
// `cancelled` is polled during the re-simulation.
BackfillResult backfillRun(RunArchive& archive, const std::string& id, const ServerDefaults& defaults,
                           const std::atomic<bool>& cancelled);

class ArchiveBackfill {
 public:
  static constexpr auto kPollInterval = std::chrono::milliseconds(250);
  // A run whose fill did not close its gaps (the write failed) is tried again after this.
  static constexpr auto kRetryAfter = std::chrono::seconds(30);

  ArchiveBackfill(RunArchive& archive, ServerDefaults defaults);
  // Stops the thread (a re-simulation in progress is abandoned; its gaps stay open).
  ~ArchiveBackfill();
  ArchiveBackfill(const ArchiveBackfill&) = delete;
  ArchiveBackfill& operator=(const ArchiveBackfill&) = delete;

 private:
  void loop();

  RunArchive& archive_;
  const ServerDefaults defaults_;
  std::atomic<bool> stopping_{false};
  std::mutex mutex_;
  std::condition_variable wake_;
  std::map<std::string, std::chrono::steady_clock::time_point> attempted_;  // runs still listed
  std::thread thread_;
};

}  // namespace amsim::engine
