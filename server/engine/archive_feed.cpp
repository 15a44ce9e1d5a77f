#include "server/engine/archive_feed.hpp"

#include <utility>

namespace amsim::engine {

ArchiveFeed::ArchiveFeed(RunArchive& archive, std::string run_id, std::uint64_t every_steps)
    : archive_(archive), run_id_(std::move(run_id)), every_steps_(every_steps), flushed_at_(Clock::now()) {
  chunk_.reserve(kChunkStartSamples);
}

void ArchiveFeed::record(const sim::Sample& s) {
  if (s.step % every_steps_ != 0) return;
  chunk_.push_back(s);
  if (chunk_.size() >= kChunkSamples) flush();
}

void ArchiveFeed::recordControl(const AppliedControl& c) {
  if (controls_.capacity() == 0) controls_.reserve(kChunkControls);
  controls_.push_back(c);
  if (controls_.size() >= kChunkControls) flush();
}

void ArchiveFeed::flushIfDue(Clock::time_point now) {
  if ((!chunk_.empty() || !controls_.empty()) && now - flushed_at_ >= kFlushInterval) flush();
}

void ArchiveFeed::flush() {
  flushed_at_ = Clock::now();
  if (!controls_.empty()) {
    archive_.appendControls(run_id_, std::move(controls_));
    controls_ = {};
  }
  if (chunk_.empty()) return;
  const std::size_t n = chunk_.size();
  if (!archive_.appendSamples(run_id_, std::move(chunk_))) dropped_ += n;
  chunk_ = archive_.spareChunk();
  chunk_.clear();
  chunk_.reserve(kChunkStartSamples);
}

}  // namespace amsim::engine
