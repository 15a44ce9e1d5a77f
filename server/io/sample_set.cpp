#include "server/io/sample_set.hpp"

#include "server/io/result_json.hpp"
#include "server/io/scenario_json.hpp"

namespace amsim::io {

nlohmann::json sampleSetToJson(const std::string& session_id, const SampleSet& set) {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& s : set.samples) {
    nlohmann::json j = sampleToJson(s);
    j.erase("type");
    list.push_back(std::move(j));
  }
  return {{"session", session_id},
          {"source", set.source},
          {"retained", set.retained},
          {"capacity", set.capacity ? nlohmann::json(*set.capacity) : nlohmann::json(nullptr)},
          {"every_steps", set.every_steps},
          {"count", set.samples.size()},
          {"samples", std::move(list)}};
}

void nameColumns(SampleSet& set, const sim::Scenario& scenario) {
  set.coordinate_names = sim::coordinateNames(scenario);
  set.linear = sim::linearCoordinates(scenario);
}

void nameColumns(SampleSet& set, const nlohmann::json& document) {
  if (!document.is_object() || !document.contains("model") || !document["model"].is_object()) return;
  const nlohmann::json& model = document["model"];
  if (!model.contains("urdf") && !model.contains("urdf_text")) return;
  try {
    nameColumns(set, scenarioFromJson(document));
  } catch (const std::exception&) {
    // A stored scenario that this version no longer reads: positional names are still
    // the right number of columns.
  }
}

std::string sampleSetToCsv(const SampleSet& set) {
  CoordinateNames names = set.coordinate_names;
  const int m = set.samples.empty() ? kDof : static_cast<int>(set.samples.front().xi.size());
  // Without names, a column per coordinate the samples have (the header must match the rows).
  if (names.empty() && m != kDof)
    for (int i = 0; i < m; ++i) names.push_back(coordinateLabel(i));
  std::string out = csvHeader(names, set.linear);
  for (const auto& s : set.samples) appendCsvRow(out, s);
  return out;
}

nlohmann::json runExportDocument(nlohmann::json run, nlohmann::json commands, nlohmann::json samples) {
  return {{"format", "amsim-run-export"},
          {"version", 1},
          {"run", std::move(run)},
          {"commands", std::move(commands)},
          {"samples", std::move(samples)}};
}

}  // namespace amsim::io
