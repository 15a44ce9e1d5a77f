#include "server/io/mcap_export.hpp"

#include "amsim/version.hpp"
#include "server/io/foxglove_messages.hpp"
#include "server/io/mcap_writer.hpp"
#include "server/io/scenario_json.hpp"

#include <algorithm>
#include <limits>
#include <map>

namespace amsim::io {

using nlohmann::json;
namespace fg = foxglove;

std::vector<std::pair<double, json>> runEvents(const json& run, const json& commands, double t0, double t_last) {
  std::vector<std::pair<double, json>> events;
  events.push_back({t0, {{"type", "state"}, {"state", "running"}}});
  for (const auto& c : commands)
    if (c.value("status", "") == "applied") events.push_back({c.value("t", 0.0), {{"type", "command"}, {"command", c}}});
  if (run.contains("state") && run["state"] != "running" && run["state"] != "paused") {
    json end = {{"type", "state"}, {"state", run["state"]}};
    if (run.contains("reason") && run["reason"].is_string()) end["reason"] = run["reason"];
    events.push_back({run.value("t", t_last), end});
  }
  std::stable_sort(events.begin(), events.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return events;
}

std::string runToMcap(const json& run, const json& commands, const SampleSet& set) {
  const std::string id = run.value("id", std::string("run"));
  const sim::Scenario scenario = scenarioFromJson(run.at("scenario"));
  const fg::Vehicle vehicle(scenario);

  McapWriter writer("amsim " + std::string(kVersion));
  std::map<fg::Topic, std::uint16_t> channel;
  for (fg::Topic topic : {fg::Topic::kState, fg::Topic::kControl, fg::Topic::kTransforms, fg::Topic::kEvents,
                          fg::Topic::kScene, fg::Topic::kReferencePath}) {
    const std::uint16_t schema = writer.addSchema(fg::schemaName(topic), "jsonschema", fg::schemaText(topic, vehicle));
    channel[topic] = writer.addChannel(schema, fg::topicName(topic, id), "json");
  }

  const double t0 = set.samples.empty() ? 0.0 : set.samples.front().t;
  writer.addMessage(channel[fg::Topic::kScene], fg::simTimeNs(t0), fg::scenePayload(vehicle, id, t0));
  writer.addMessage(channel[fg::Topic::kReferencePath], fg::simTimeNs(t0), fg::referencePathPayload(scenario, t0));

  // Events at their sim times, merged into the sample stream so log times never go back.
  const auto events = runEvents(run, commands, t0, set.samples.empty() ? t0 : set.samples.back().t);
  std::size_t next_event = 0;
  auto eventsUpTo = [&](double t) {
    for (; next_event < events.size() && events[next_event].first <= t; ++next_event) {
      const auto& [et, e] = events[next_event];
      writer.addMessage(channel[fg::Topic::kEvents], fg::simTimeNs(et), fg::logPayload(e, id, et));
    }
  };

  for (const sim::Sample& s : set.samples) {
    eventsUpTo(s.t);
    const std::uint64_t ns = fg::simTimeNs(s.t);
    writer.addMessage(channel[fg::Topic::kState], ns, fg::statePayload(s, vehicle.coordinateNames()));
    writer.addMessage(channel[fg::Topic::kControl], ns, fg::controlPayload(s, vehicle.coordinateNames()));
    writer.addMessage(channel[fg::Topic::kTransforms], ns, fg::transformsPayload(vehicle, s, id));
  }
  eventsUpTo(std::numeric_limits<double>::infinity());
  return writer.finish();
}

}  // namespace amsim::io
