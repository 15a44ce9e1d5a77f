#include "server/engine/sample_query.hpp"

#include "server/engine/api_error.hpp"
#include "server/io/result_json.hpp"

namespace amsim::engine {

nlohmann::json runExportDocument(nlohmann::json run, nlohmann::json commands, nlohmann::json samples) {
  return {{"format", "amsim-run-export"},
          {"version", 1},
          {"run", std::move(run)},
          {"commands", std::move(commands)},
          {"samples", std::move(samples)}};
}

std::string renderSamples(const std::string& session_id, const std::vector<sim::Sample>& picked,
                          const SampleQuery& query, const nlohmann::json& header_fields) {
  if (query.csv) {
    std::string out = io::csvHeader();
    for (const auto& s : picked) io::appendCsvRow(out, s);
    return out;
  }
  nlohmann::json list = nlohmann::json::array();
  for (const auto& s : picked) {
    nlohmann::json j = io::sampleToJson(s);
    j.erase("type");
    list.push_back(std::move(j));
  }
  nlohmann::json out = {{"session", session_id}};
  for (const auto& [k, v] : header_fields.items()) out[k] = v;
  out["count"] = picked.size();
  out["samples"] = std::move(list);
  return toText(out);
}

}  // namespace amsim::engine
