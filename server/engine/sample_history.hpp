// The samples a live session keeps for GET /samples: every `every_steps`-th step, in a
// ring of fixed capacity (the oldest are overwritten; the archive keeps the whole run).
// The ring is stored in blocks taken as samples arrive, so a session holds memory for
// what it recorded, not for the capacity, and growing never copies what is stored.
#pragma once

#include "server/engine/sample_query.hpp"
#include "server/io/sample_set.hpp"
#include "sim/sample.hpp"

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace amsim::engine {

class SampleHistory {
 public:
  // 128 samples, about 79 KB: below malloc's mmap threshold, so a block comes from memory the
  // allocator already holds, and one allocation serves 1.28 s of a 100 Hz history.
  static constexpr std::size_t kBlockSamples = 128;

  SampleHistory(std::size_t capacity, std::uint64_t every_steps);

  // Keeps the sample when its step is on the history's grid.
  void record(const sim::Sample& s);
  // The retained samples the query picks, oldest first.
  io::SampleSet pick(const SampleQuery& query) const;
  // Frees every retained sample (an ended run that the archive holds whole); later records
  // are ignored.
  void release();

  std::size_t retained() const { return size_; }
  std::size_t capacity() const { return capacity_; }
  std::uint64_t everySteps() const { return every_steps_; }
  std::uint64_t recorded() const { return recorded_; }
  bool released() const { return released_; }

 private:
  sim::Sample& at(std::size_t index) { return blocks_[index / kBlockSamples][index % kBlockSamples]; }
  const sim::Sample& at(std::size_t index) const {
    return blocks_[index / kBlockSamples][index % kBlockSamples];
  }

  const std::size_t capacity_;
  const std::uint64_t every_steps_;
  std::vector<std::unique_ptr<sim::Sample[]>> blocks_;
  std::size_t size_ = 0;  // retained samples
  std::size_t head_ = 0;  // index of the oldest sample once full
  std::uint64_t recorded_ = 0;
  bool released_ = false;
};

}  // namespace amsim::engine
