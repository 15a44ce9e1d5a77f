#include "server/engine/applied_control.hpp"

#include "server/io/json_read.hpp"
#include "sim/core/error.hpp"

namespace amsim::engine {

using nlohmann::json;

json appliedControlToJson(const AppliedControl& c) {
  json u = json::array();
  for (Eigen::Index i = 0; i < c.u.size(); ++i) u.push_back(c.u[i]);
  return {{"step", c.step}, {"seq", c.seq}, {"u", std::move(u)}};
}

json appliedControlsToJson(const std::vector<AppliedControl>& log) {
  json out = json::array();
  for (const AppliedControl& c : log) out.push_back(appliedControlToJson(c));
  return out;
}

AppliedControl appliedControlFromJson(const json& j, const std::string& path, int coordinates) {
  if (!j.is_object()) throw fieldError(path, path + " must be an object {step, seq, u}", "invalid_type");
  AppliedControl c;
  for (const char* key : {"step", "seq"}) {
    if (!j.contains(key) || !j[key].is_number_unsigned())
      throw fieldError(path + "." + key, path + "." + key + " must be a non-negative integer", "invalid_type");
  }
  c.step = j["step"].get<std::uint64_t>();
  c.seq = j["seq"].get<std::uint64_t>();
  if (!j.contains("u") || !j["u"].is_array())
    throw fieldError(path + ".u", path + ".u must be an array of numbers, one per coordinate", "invalid_type");
  if (j["u"].size() != static_cast<std::size_t>(coordinates))
    throw fieldError(path + ".u",
                     path + ".u has " + std::to_string(j["u"].size()) + " values; the vehicle has " +
                         std::to_string(coordinates) + " coordinates",
                     "invalid_length");
  c.u = io::readCoordinates(VecN::Zero(coordinates), j["u"], path + ".u");
  return c;
}

}  // namespace amsim::engine
