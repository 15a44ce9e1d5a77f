// A request for recorded samples (GET /api/sessions/{id}/samples, `amsim runs export`):
// a time window, a thinning and which store to read. Live sessions and archived runs pick
// samples with the same SamplePicker and answer with an io::SampleSet.
#pragma once

#include "sim/sample.hpp"

#include <cstdint>
#include <limits>

namespace amsim::engine {

struct SampleQuery {
  double from = -std::numeric_limits<double>::infinity();
  double to = std::numeric_limits<double>::infinity();
  std::uint64_t every = 1;  // every Nth retained sample
  // false: the samples at the run's history rate (history_hz), as a live session keeps
  // them; true: every sample the archive holds (archive_hz).
  bool full_archive = false;
  std::uint64_t step_multiple = 1;  // keep only samples whose step is a multiple of this
};

// Keeps the samples in [from, to], then every Nth of those.
class SamplePicker {
 public:
  explicit SamplePicker(const SampleQuery& query) : query_(query) {}
  bool wants(const sim::Sample& s) {
    if (s.t < query_.from || s.t > query_.to || s.step % query_.step_multiple != 0) return false;
    return index_++ % query_.every == 0;
  }

 private:
  const SampleQuery& query_;
  std::uint64_t index_ = 0;
};

}  // namespace amsim::engine
