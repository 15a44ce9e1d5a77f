// The Foxglove channels of a session, as JSON: their schemas (JSON Schema strings that
// Foxglove and Lichtblick accept: every object typed with its properties, no null types,
// no type unions) and the message payloads (no NaN or Infinity: a non-finite number is
// left out). The live WebSocket and the MCAP export both write these, so a recorded run
// and a live one look the same.
#pragma once

#include "control/controller.hpp"
#include "server/io/foxglove_vehicle.hpp"
#include "sim/model.hpp"
#include "sim/sample.hpp"
#include "sim/scenario.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace amsim::io::foxglove {

// A session's topics. kTransforms is the one /tf shared by every session.
enum class Topic : std::uint8_t { kState, kControl, kEvents, kScene, kReferencePath, kTransforms };
inline constexpr Topic kSessionTopics[] = {Topic::kState, Topic::kControl, Topic::kEvents, Topic::kScene,
                                           Topic::kReferencePath};

// "/amsim/<id>/state", ..., "/tf".
std::string topicName(Topic topic, std::string_view session_id);
// "amsim.State", "amsim.Control", "foxglove.Log", "foxglove.SceneUpdate",
// "foxglove.PosesInFrame", "foxglove.FrameTransforms".
const char* schemaName(Topic topic);
// The JSON Schema of the topic's messages, as text: the paper vehicle's, and a vehicle's
// (State and Control keyed by its coordinate names).
const std::string& schemaText(Topic topic);
const std::string& schemaText(Topic topic, const Vehicle& vehicle);
std::string stateSchemaText(const std::vector<std::string>& coordinate_names);
std::string controlSchemaText(const std::vector<std::string>& coordinate_names);

// Nanoseconds of sim time (the stamp of every message).
std::uint64_t simTimeNs(double t);
// A sim time as text for people: the stamp's nanoseconds as decimal seconds without
// trailing zeros ("190.0255", "0.213", "2"), never the binary double's tail
// (190.02550000000002).
std::string formatSimTime(double t);

// Payloads. Frame ids are "world", "<id>/reference" and "<id>/<frame>" for the vehicle's
// frames (foxglove_vehicle.hpp: "<id>/base_link", "<id>/link1", "<id>/link2" for the
// paper's). Coordinates are keyed by the vehicle's names (without: the paper's).
std::string statePayload(const sim::Sample& sample);
std::string controlPayload(const sim::Sample& sample);
std::string statePayload(const sim::Sample& sample, const std::vector<std::string>& coordinate_names);
std::string controlPayload(const sim::Sample& sample, const std::vector<std::string>& coordinate_names);
// world -> base_link, each body's frame from its parent's and each fixed frame from its
// body's, posed at the sample's xi (Vehicle::poses), and world -> reference at the
// sample's reference (xi_ref: position, R = Rz Ry Rx of its attitude), so the reference
// marker moves with the sim time.
std::string transformsPayload(const Vehicle& vehicle, const sim::Sample& sample, std::string_view session_id);
// The vehicle's shapes, one entity per body frame (frame-locked, so the transforms move
// them; the root's is "<id>/body"), and the reference marker.
std::string scenePayload(const Vehicle& vehicle, std::string_view session_id, double t);
// The reference trajectory's poses in the world frame, over the run (its first 60 s when
// it runs until stopped), at referencePathStep apart and at each step's jump, at most
// kMaxPathPoses of them (a longer run: the first kMaxPathPoses steps' worth).
inline constexpr int kPathPosesPerPeriod = 48;       // per period of the fastest sinusoid
inline constexpr int kPathPosesPerTransition = 32;   // per smooth step
inline constexpr int kMaxPathPoses = 12000;
double referencePathStep(const sim::Reference& reference, double span);
std::string referencePathPayload(const sim::Scenario& scenario, double t);
// A session event ("state", "command", "deleted", as the stream sends them) as a
// foxglove.Log line.
std::string logPayload(const nlohmann::json& event, std::string_view session_id, double t);

// The session's gains as Foxglove parameters "/amsim/<id>/gains/<name>": a gain held as
// one number is float64, one set per coordinate a float64_array of 6 + n.
struct GainParameter {
  std::string name;         // the gain's name ("k1")
  bool per_coordinate;
  std::vector<double> values;  // 1 or 6 + n
};
std::vector<GainParameter> gainParameters(const control::ControllerGains& gains);
std::string parameterPrefix(std::string_view session_id);  // "/amsim/<id>/gains/"

}  // namespace amsim::io::foxglove
