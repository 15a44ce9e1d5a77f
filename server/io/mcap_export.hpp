// A whole run as an MCAP file: the channels, schemas and messages a Foxglove connection
// bound to the run would see (/amsim/<id>/state, control, events, scene, reference_path
// and /tf), every sample given, each message stamped with its sim time.
#pragma once

#include "server/io/sample_set.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <utility>
#include <vector>

namespace amsim::io {

// `run` is the run's description (GET /api/sessions/{id}: id, scenario, state, t, ...),
// `commands` its command log. Throws amsim::Error when the stored scenario cannot be read.
// A recorded run's events as foxglove.Log takes them, by sim time: "running" at t0, each
// applied command at its time, and the end state (with its reason) at the run's t (or
// t_last). Shared with the /foxglove replay of an ended run.
std::vector<std::pair<double, nlohmann::json>> runEvents(const nlohmann::json& run, const nlohmann::json& commands,
                                                         double t0, double t_last);

std::string runToMcap(const nlohmann::json& run, const nlohmann::json& commands, const SampleSet& samples);

}  // namespace amsim::io
