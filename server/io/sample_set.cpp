#include "server/io/sample_set.hpp"

#include "server/io/result_json.hpp"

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

std::string sampleSetToCsv(const SampleSet& set) {
  std::string out = csvHeader();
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
