#include "server/engine/archive_feed.hpp"

#include <algorithm>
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

void ArchiveFeed::flush(bool last) {
  flushed_at_ = Clock::now();
  if (!controls_.empty()) {
    archive_.appendControls(run_id_, std::move(controls_));
    controls_ = {};
  }
  if (!chunk_.empty()) handOver(last);
  if (last) {
    // The run is over: an ended session kept in memory holds no chunk buffers (a reserved
    // chunk is 35 KB, and a thousand kept sessions would hold 35 MB of them).
    std::vector<sim::Sample>().swap(chunk_);
    std::vector<AppliedControl>().swap(controls_);
  }
}

void ArchiveFeed::handOver(bool last) {
  const std::size_t n = chunk_.size();
  const std::uint64_t first = chunk_.front().step, final_step = chunk_.back().step;
  if (!archive_.appendSamples(run_id_, std::move(chunk_))) {
    // Refused: the chunk is still ours. Keep it for the next flush while it can grow;
    // give it up as a gap when it is full or the run is over.
    if (!last && n < kChunkSamples) return;
    const SampleGap gap{first, final_step, n, ""};
    gaps_.push_back(gap);
    dropped_ += n;
    archive_.sampleGap(run_id_, gap);
    chunk_.clear();
    return;
  }
  chunk_ = archive_.spareChunk();
  chunk_.clear();
  chunk_.reserve(kChunkStartSamples);
}

void ArchiveFeed::annotate(nlohmann::json& status) const {
  status["every_steps"] = every_steps_;
  if (gaps_.empty()) return;
  // The archive lists a gap once it is written (or says it is backfilled); until then
  // the feed's own list says the run has lost samples, so it never reads as complete.
  if (status.contains("gaps") || status.contains("backfilled")) return;
  nlohmann::json list = nlohmann::json::array();
  for (const auto& g : gaps_) list.push_back({{"first_step", g.first_step}, {"last_step", g.last_step}, {"samples", g.samples}});
  status["gaps"] = std::move(list);
  status["samples_dropped"] = std::max(status.value("samples_dropped", std::uint64_t{0}), dropped_);
  if (status.value("state", "") != "failed") status["state"] = "incomplete";
}

}  // namespace amsim::engine
