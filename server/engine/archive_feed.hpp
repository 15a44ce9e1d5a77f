// A session's samples on their way to the RunArchive: every `every_steps`-th step is
// collected into a chunk that is handed over when full or when it has waited
// kFlushInterval of wall time, so a killed process loses at most about that much.
//
// The hand-over never blocks (RunArchive::appendSamples is a lock-free push). A chunk the
// archive refuses (its queue is at its bound) stays here and is offered again at the next
// flush, growing meanwhile; once it is full (kChunkSamples) or the run ends and it is still
// refused, it becomes a gap: its first and last step are reported to the archive
// (sampleGap), which shows the run as "incomplete" until a backfill has re-simulated and
// stored the missing samples (engine/archive_backfill). An external-controller session's
// applied controls (every one, whatever the sample rate) travel in chunks of their own and
// are never refused.
#pragma once

#include "server/engine/run_archive.hpp"
#include "sim/sample.hpp"

#include <nlohmann/json.hpp>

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
  // Offers a partial chunk that has waited long enough.
  void flushIfDue(Clock::time_point now);
  // Offers the chunk now; at the run's end (`last`) a refused chunk becomes a gap at once.
  void flush(bool last = false);

  std::uint64_t everySteps() const { return every_steps_; }
  std::uint64_t dropped() const { return dropped_; }
  const std::vector<SampleGap>& gaps() const { return gaps_; }
  // Completes a description's "archive" status (RunArchive::status) with what only the
  // feed knows yet: the sample rate, and gaps the archive has not written so far.
  void annotate(nlohmann::json& status) const;

 private:
  void handOver(bool last);

  RunArchive& archive_;
  const std::string run_id_;
  const std::uint64_t every_steps_;
  std::vector<sim::Sample> chunk_;
  std::vector<AppliedControl> controls_;
  Clock::time_point flushed_at_;
  std::uint64_t dropped_ = 0;
  std::vector<SampleGap> gaps_;
};

}  // namespace amsim::engine
