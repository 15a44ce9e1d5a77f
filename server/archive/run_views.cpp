#include "server/archive/run_views.hpp"

namespace amsim::archive {

using nlohmann::json;

namespace {

// Why a run shown to a reader without a server is interrupted although its row says live.
constexpr const char* kNoServerReason =
    "the server stopped while the run was live (no server holds the data dir now)";

bool isLiveState(const std::string& state) { return state == "running" || state == "paused"; }

// Overlays the row's position on a stored description (or brief) when that is older than
// the row, or the run was interrupted. Returns whether the run counts as interrupted.
bool overlayPosition(json& run, const RunPosition& row, bool server_running) {
  const bool interrupted = row.state == "interrupted" || (isLiveState(row.state) && !server_running);
  if (!interrupted && row.ended) return false;
  run["state"] = interrupted ? "interrupted" : row.state;
  const std::string& reason = interrupted && row.reason.empty() ? std::string(kNoServerReason) : row.reason;
  if (!reason.empty()) run["reason"] = reason;
  run["t"] = row.t;
  run["steps"] = row.steps;
  return interrupted;
}

// Stored JSON that does not parse still names its run.
json parseStored(const std::string& text, const std::string& id) {
  json run = json::parse(text, nullptr, false);
  if (run.is_discarded()) run = {{"id", id}};
  return run;
}

}  // namespace

json briefOf(const json& describe) {
  json brief = json::object();
  for (const char* key : engine::kBriefFields)
    if (describe.contains(key)) brief[key] = describe[key];
  return brief;
}

json transitionJson(const engine::StateTransition& transition) {
  return {{"state", transition.state},
          {"reason", transition.reason},
          {"t", transition.t},
          {"steps", transition.steps},
          {"at", transition.at}};
}

StoredArchiveFacts factsOf(const StoredRun& row) {
  return {row.position.state,
          static_cast<std::uint64_t>(row.samples_stored),
          static_cast<std::uint64_t>(row.samples_dropped),
          static_cast<std::uint64_t>(row.backfilled),
          row.archive_error,
          row.gaps};
}

json archiveStatus(const StoredArchiveFacts& row, const RecordingStatus* recording, bool server_running) {
  const std::string& error = recording && !recording->error.empty() ? recording->error : row.error;
  const std::vector<engine::SampleGap>& gaps = recording ? recording->gaps : row.gaps;
  std::string state;
  if (!error.empty()) state = "failed";
  else if (!gaps.empty()) state = "incomplete";  // never "complete" with a sample missing
  else if (recording && !recording->end_written) state = "recording";
  else if (row.db_state == "interrupted" || (isLiveState(row.db_state) && !server_running)) state = "interrupted";
  else if (isLiveState(row.db_state)) state = "recording";
  else state = "complete";
  json j = {{"state", state},
            {"samples_stored", recording ? recording->stored : row.stored},
            {"samples_dropped", recording ? recording->dropped : row.dropped}};
  if (!gaps.empty()) {
    json list = json::array();
    for (const auto& g : gaps) {
      json entry = {{"first_step", g.first_step}, {"last_step", g.last_step}, {"samples", g.samples}};
      if (!g.error.empty()) entry["error"] = g.error;
      list.push_back(std::move(entry));
    }
    j["gaps"] = std::move(list);
  }
  if (row.backfilled > 0) j["backfilled"] = row.backfilled;
  if (!error.empty()) j["error"] = error;
  return j;
}

json describeStoredRun(const std::string& id, const StoredRun& row, const RecordingStatus* recording,
                       bool server_running) {
  json run = parseStored(row.describe, id);
  // Without a final description (the run is live, or the process died first) the run is
  // what its rows say, up to its last stored sample.
  const bool interrupted = overlayPosition(run, row.position, server_running);
  if (interrupted || !row.position.ended) run["commands"] = row.commands;
  if (interrupted) run["metrics"] = nullptr;
  const std::uint64_t every = run.contains("archive") && run["archive"].is_object()
                                  ? run["archive"].value("every_steps", std::uint64_t{1})
                                  : 1;
  json status = archiveStatus(factsOf(row), recording, server_running);
  status["every_steps"] = every;
  run["archive"] = std::move(status);
  // Sessions of an earlier process lose their live-only fields when they become archived.
  run["archived"] = true;
  run["subscribers"] = 0;
  return run;
}

std::optional<json> listStoredBrief(const StoredBrief& row, bool server_running) {
  if (row.brief.empty()) return std::nullopt;
  json brief = parseStored(row.brief, row.id);
  overlayPosition(brief, row.position, server_running);
  brief["archived"] = true;
  return brief;
}

json briefOfDescribed(const json& described) {
  json brief = briefOf(described);
  brief["archived"] = true;
  return brief;
}

}  // namespace amsim::archive
