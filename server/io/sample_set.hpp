// Recorded samples of one run as a reader asked for them (GET /api/sessions/{id}/samples,
// `amsim runs export`), typed, and their two renderings. Live sessions and archived runs
// both answer with a SampleSet, so they read alike.
#pragma once

#include "sim/sample.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace amsim::io {

struct SampleSet {
  std::string source;                   // "memory" or "archive"
  std::uint64_t retained = 0;           // samples the source holds for the run
  std::optional<std::uint64_t> capacity;  // the memory ring's size; none for the archive
  std::uint64_t every_steps = 1;        // steps between the source's samples
  std::vector<sim::Sample> samples;     // the picked ones, in step order
};

// {"session", "source", "retained", "capacity", "every_steps", "count", "samples": [...]}
nlohmann::json sampleSetToJson(const std::string& session_id, const SampleSet& set);
// A header row with units, then one row per sample.
std::string sampleSetToCsv(const SampleSet& set);

// The whole record of a run (GET /api/sessions/{id}/export, `amsim runs export --format
// json`): {"format": "amsim-run-export", "version": 1, "run", "commands", "samples"}.
nlohmann::json runExportDocument(nlohmann::json run, nlohmann::json commands, nlohmann::json samples);

}  // namespace amsim::io
