// A request for recorded samples (GET /api/sessions/{id}/samples, `amsim runs export`) and
// the one renderer of its answer, so that live sessions and archived runs reply alike.
#pragma once

#include "sim/sample.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace amsim::engine {

struct SampleQuery {
  double from = -std::numeric_limits<double>::infinity();
  double to = std::numeric_limits<double>::infinity();
  std::uint64_t every = 1;  // every Nth retained sample
  bool csv = false;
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

// The whole record of a run (GET /api/sessions/{id}/export, `amsim runs export --format
// json`): {"format": "amsim-run-export", "version": 1, "run", "commands", "samples"}.
nlohmann::json runExportDocument(nlohmann::json run, nlohmann::json commands, nlohmann::json samples);

// CSV (header row with units) or {"session", <header fields>, "count", "samples": [...]}.
std::string renderSamples(const std::string& session_id, const std::vector<sim::Sample>& picked,
                          const SampleQuery& query, const nlohmann::json& header_fields);

}  // namespace amsim::engine
