// The Foxglove channels of a session, as JSON: their schemas (JSON Schema strings that
// Foxglove and Lichtblick accept: every object typed with its properties, no null types,
// no type unions) and the message payloads (no NaN or Infinity: a non-finite number is
// left out). The live WebSocket and the MCAP export both write these, so a recorded run
// and a live one look the same.
#pragma once

#include "control/controller.hpp"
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
// The JSON Schema of the topic's messages, as text.
const std::string& schemaText(Topic topic);

// Nanoseconds of sim time (the stamp of every message).
std::uint64_t simTimeNs(double t);
// A sim time as text for people: the stamp's nanoseconds as decimal seconds without
// trailing zeros ("190.0255", "0.213", "2"), never the binary double's tail
// (190.02550000000002).
std::string formatSimTime(double t);

// Payloads. Frame ids are "world" and "<id>/base_link", "<id>/link1", "<id>/link2",
// "<id>/reference".
std::string statePayload(const sim::Sample& sample);
std::string controlPayload(const sim::Sample& sample);
// world -> base_link -> link1 -> link2 from sim::Model::pose at the sample's state, and
// world -> reference at the sample's reference (xi_ref: position, R = Rz Ry Rx of its
// attitude), so the reference marker moves with the sim time.
std::string transformsPayload(const sim::Model& model, const sim::Sample& sample, std::string_view session_id);
// The body, four rotor discs, the two links and the reference marker, one entity per frame
// (frame-locked, so the transforms move them), sized from the scenario's model.
std::string scenePayload(const sim::Scenario& scenario, std::string_view session_id, double t);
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
// one number is float64, one set per coordinate a float64_array of 8.
struct GainParameter {
  std::string name;         // the gain's name ("k1")
  bool per_coordinate;
  std::vector<double> values;  // 1 or 8
};
std::vector<GainParameter> gainParameters(const control::ControllerGains& gains);
std::string parameterPrefix(std::string_view session_id);  // "/amsim/<id>/gains/"

}  // namespace amsim::io::foxglove
