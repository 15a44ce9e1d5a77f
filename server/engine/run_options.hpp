// How a session runs, read from its run document: {"scenario": {...}, "mode":
// "realtime"|"fast", "rate": 1.0, "stream_hz": 30, "dds_hz": 100, "history_hz": 1000,
// "archive_hz": 100, "replay": [command log entries], "replay_of": "<id>", "controls":
// [applied-control log entries], "convergence": false}. It is what a client sends to create
// a session and what a stored run is replayed from, so the engine reads it itself; the
// front ends only hand it over.
#pragma once

#include "control/controller.hpp"
#include "server/engine/applied_control.hpp"
#include "sim/disturbance.hpp"
#include "sim/scenario.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace amsim::engine {

enum class RunMode { kRealtime, kFast };

// A gain or disturbance change to apply so that it takes effect at a given step: how a
// command log replays.
struct ScheduledChange {
  std::uint64_t step = 0;
  std::optional<control::ControllerGains> gains;
  std::optional<sim::Disturbance> disturbance;
};

struct ServerDefaults {
  double stream_hz = 30.0;
  double dds_hz = 100.0;
  double history_hz = 1000.0;
  double archive_hz = 100.0;
  double max_duration = 0.0;  // s; 0 = no limit (and open-ended runs allowed)
};

struct RunOptions {
  RunMode mode = RunMode::kRealtime;
  double rate = 1.0;         // sim seconds per wall second (real-time mode)
  double stream_hz = 30.0;   // default telemetry rate for subscribers
  double dds_hz = 100.0;     // 0 = every step
  double history_hz = 1000.0;  // recorded samples per sim second for GET /samples
  double archive_hz = 100.0;  // archived samples per sim second (0 = every step)
  std::vector<ScheduledChange> replay;  // sorted by step
  // A replayed command log's stop: the session stops after this step (0 = no stop).
  std::uint64_t stop_step = 0;
  std::string replay_of;  // id of the run this one replays ("" = none)
  // Fast sessions only: also run the submitted scenario at dt, dt/2 and dt/4 in the
  // background and report the convergence table in the session's description.
  bool convergence = false;
  // An external-controller run replayed from its applied-control log ("controls"): the
  // logged u are applied at their steps and no controller is attached.
  std::optional<std::vector<AppliedControl>> replay_controls;  // sorted by step
  // {"id", "run"} of the study run this session was started from (never read from a
  // client's body: StudyService sets it); null otherwise.
  nlohmann::json study;
};

struct SessionSpec {
  std::unique_ptr<sim::Scenario> scenario;
  RunOptions options;
};

// Validates the whole document; throws amsim::Error (kInvalidInput) naming the field.
SessionSpec parseSessionSpec(const nlohmann::json& body, const ServerDefaults& defaults);

const char* modeName(RunMode mode);

// Steps between two emitted samples for a rate in Hz (0 or above 1/dt: every step).
std::uint64_t decimationSteps(double hz, double dt);

}  // namespace amsim::engine
