// The samples a live session keeps for GET /samples: every `every_steps`-th step, in a
// ring of fixed capacity (the oldest are overwritten; the archive keeps the whole run).
#pragma once

#include "server/engine/sample_query.hpp"
#include "server/io/sample_set.hpp"
#include "sim/sample.hpp"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace amsim::engine {

class SampleHistory {
 public:
  SampleHistory(std::size_t capacity, std::uint64_t every_steps);

  // Keeps the sample when its step is on the history's grid.
  void record(const sim::Sample& s);
  // The retained samples the query picks, oldest first.
  io::SampleSet pick(const SampleQuery& query) const;

  std::size_t retained() const { return ring_.size(); }
  std::size_t capacity() const { return capacity_; }
  std::uint64_t everySteps() const { return every_steps_; }
  std::uint64_t recorded() const { return recorded_; }

 private:
  const std::size_t capacity_;
  const std::uint64_t every_steps_;
  std::vector<sim::Sample> ring_;
  std::size_t head_ = 0;  // index of the oldest sample once full
  std::uint64_t recorded_ = 0;
};

}  // namespace amsim::engine
