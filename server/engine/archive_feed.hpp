// A session's samples on their way to the RunArchive: every `every_steps`-th step is
// collected into a chunk that is handed over when full or when it has waited
// kFlushInterval of wall time, so a killed process loses at most about that much. The
// archive queues and returns; a chunk it cannot take is counted here, never waited for.
// An external-controller session's applied controls (every one, whatever the sample
// rate) travel the same way in chunks of their own.
#pragma once

#include "server/engine/run_archive.hpp"
#include "sim/sample.hpp"

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

namespace amsim::engine {

class ArchiveFeed {
 public:
  using Clock = std::chrono::steady_clock;
  static constexpr auto kFlushInterval = std::chrono::milliseconds(500);
  static constexpr std::size_t kChunkSamples = 512;
  // A chunk starts this large and grows if needed: a real-time session at 100 Hz fills 50
  // samples (30 KB) a flush interval, and a small buffer comes from memory the allocator
  // already has, where a full one (315 KB) is mapped afresh and page-faults as it fills.
  static constexpr std::size_t kChunkStartSamples = 64;
  static constexpr std::size_t kChunkControls = 4096;

  ArchiveFeed(RunArchive& archive, std::string run_id, std::uint64_t every_steps);

  void record(const sim::Sample& s);
  void recordControl(const AppliedControl& c);
  // Hands over a partial chunk that has waited long enough.
  void flushIfDue(Clock::time_point now);
  void flush();

  std::uint64_t everySteps() const { return every_steps_; }
  std::uint64_t dropped() const { return dropped_; }

 private:
  RunArchive& archive_;
  const std::string run_id_;
  const std::uint64_t every_steps_;
  std::vector<sim::Sample> chunk_;
  std::vector<AppliedControl> controls_;
  Clock::time_point flushed_at_;
  std::uint64_t dropped_ = 0;
};

}  // namespace amsim::engine
