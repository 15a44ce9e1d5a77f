// How a stored run reads back as JSON: the description and brief of an archived run are
// its stored JSON with the row's newer position laid over it, marked archived, with an
// "archive" status that also reflects what this process is still recording.
#pragma once

#include "server/archive/run_store.hpp"
#include "server/engine/run_record.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <vector>
#include <string>

namespace amsim::archive {

// What this process knows of a run it records, ahead of what is committed. Kept from the
// run's start until its final description is committed; after that the row says it all.
struct RecordingStatus {
  std::uint64_t stored = 0;
  std::uint64_t dropped = 0;
  bool end_written = false;  // the final description is committed
  std::string error;         // non-empty once a write for this run failed
  std::vector<engine::SampleGap> gaps;  // committed gaps
};

// What the run's row says of its archive (StoredRun's fields).
struct StoredArchiveFacts {
  std::string db_state;  // the row's state ("" for a run not read from the database)
  std::uint64_t stored = 0, dropped = 0, backfilled = 0;
  std::string error;
  std::vector<engine::SampleGap> gaps;
};

// The fields of a description that a listing shows.
nlohmann::json briefOf(const nlohmann::json& describe);

// A state change as the run's transition list shows it.
nlohmann::json transitionJson(const engine::StateTransition& transition);

// The "archive" field of a description: {"state", "samples_stored", "samples_dropped",
// "gaps"?, "backfilled"?, "error"?}, `recording` this process's status of the run if it
// records it. The state is "failed" after a failed write, "incomplete" while the run has
// gaps (open or refused), else "recording", "interrupted" or, once every sample of the
// ended run is stored, "complete".
nlohmann::json archiveStatus(const StoredArchiveFacts& row, const RecordingStatus* recording, bool server_running);
StoredArchiveFacts factsOf(const StoredRun& row);

// An archived run as GET /api/sessions/{id} shows it.
nlohmann::json describeStoredRun(const std::string& id, const StoredRun& row, const RecordingStatus* recording,
                                 bool server_running);

// An archived run as GET /api/sessions lists it; nullopt for a run stored without a brief
// (archived before schema version 3), which is listed from its description instead.
std::optional<nlohmann::json> listStoredBrief(const StoredBrief& row, bool server_running);

// The brief of a run read through describeStoredRun().
nlohmann::json briefOfDescribed(const nlohmann::json& described);

}  // namespace amsim::archive
