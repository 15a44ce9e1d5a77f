// The shapes a run is recorded in, shared by the engine (which records) and a RunArchive
// (which stores and reads back): the fields of a brief description, and the wall-clock
// timestamps. Plain declarations, no implementation.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>

namespace amsim::engine {

// The fields of a description that GET /api/sessions lists (brief); archived runs are
// listed with the same fields taken from their stored description.
inline constexpr const char* kBriefFields[] = {"id",    "state",    "controller", "scenario_name",
                                               "mode",  "rate",     "t",          "steps",
                                               "duration", "lateness", "created_at", "reason",
                                               "replay_of"};

// A session entered a state: stored in the run's transition list.
struct StateTransition {
  std::string state;   // as in a description: running, paused, finished, ...
  std::string reason;  // "" unless the state says why (stopped, diverged, failed)
  double t = 0.0;      // sim time, s
  std::uint64_t steps = 0;
  double at = 0.0;     // wall clock, Unix seconds
};

// Wall-clock time as Unix seconds: the timestamps sessions and the archive record
// (created_at, state transitions), never used for pacing (that is the steady clock).
inline double unixNow() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

}  // namespace amsim::engine
