// Recorded samples of one run as a reader asked for them (GET /api/sessions/{id}/samples,
// `amsim runs export`), typed, and their two renderings. Live sessions and archived runs
// both answer with a SampleSet, so they read alike.
#pragma once

#include "sim/sample.hpp"
#include "sim/scenario.hpp"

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
  // The vehicle's coordinate names and which are lengths (sim::coordinateNames,
  // linearCoordinates): the CSV's columns. Empty: the paper vehicle's names for 8
  // coordinates, positional ones (q1, q2, ... after the base's) for another count.
  std::vector<std::string> coordinate_names{};
  std::vector<bool> linear{};
};

// Names the set's columns after the vehicle of `scenario`.
void nameColumns(SampleSet& set, const sim::Scenario& scenario);
// The same from a stored scenario document (a run's description's `scenario`): read only
// when its model is a URDF (the closed form's names are the default). A document that no
// longer reads leaves the set's names as they were.
void nameColumns(SampleSet& set, const nlohmann::json& scenario_document);

// {"session", "source", "retained", "capacity", "every_steps", "count", "samples": [...]}
nlohmann::json sampleSetToJson(const std::string& session_id, const SampleSet& set);
// A header row with units (a column per coordinate name), then one row per sample.
std::string sampleSetToCsv(const SampleSet& set);

// The whole record of a run (GET /api/sessions/{id}/export, `amsim runs export --format
// json`): {"format": "amsim-run-export", "version": 1, "run", "commands", "samples"}.
nlohmann::json runExportDocument(nlohmann::json run, nlohmann::json commands, nlohmann::json samples);

}  // namespace amsim::io
