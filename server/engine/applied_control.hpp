// The applied-control log of an external-controller run: the u applied at each control
// instant, which (with the scenario and the command log) replays the run bit for bit with
// no controller attached.
#pragma once

#include "sim/core/types.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace amsim::engine {

// One applied external u: at `step` the session applied the command answering `seq`
// (seq == step in lockstep; an earlier request in latest mode or when held).
struct AppliedControl {
  std::uint64_t step = 0;
  std::uint64_t seq = 0;
  VecN u = VecN::Zero(kDof);
};

// {"step", "seq", "u": [one number per coordinate]}; and back for a vehicle of
// `coordinates` coordinates (throws amsim::Error naming `path`).
nlohmann::json appliedControlToJson(const AppliedControl& c);
// The whole log as the command log's "controls" array.
nlohmann::json appliedControlsToJson(const std::vector<AppliedControl>& log);
AppliedControl appliedControlFromJson(const nlohmann::json& j, const std::string& path, int coordinates);

}  // namespace amsim::engine
