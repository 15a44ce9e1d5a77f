#include "server/engine/command_log.hpp"

#include <array>
#include <string>
#include <utility>

namespace amsim::engine {

namespace {

constexpr std::array<std::pair<CommandKind, std::string_view>, 5> kKindNames = {{
    {CommandKind::kGains, "gains"},
    {CommandKind::kDisturbance, "disturbance"},
    {CommandKind::kPause, "pause"},
    {CommandKind::kResume, "resume"},
    {CommandKind::kStop, "stop"},
}};

}  // namespace

std::string_view commandKindName(CommandKind kind) {
  for (const auto& [k, name] : kKindNames)
    if (k == kind) return name;
  return "unknown";
}

std::optional<CommandKind> commandKindFromName(std::string_view name) {
  for (const auto& [k, n] : kKindNames)
    if (n == name) return k;
  return std::nullopt;
}

std::string_view commandStatusName(CommandStatus status) {
  switch (status) {
    case CommandStatus::kQueued: return "queued";
    case CommandStatus::kApplied: return "applied";
    case CommandStatus::kDiscarded: return "discarded";
  }
  return "unknown";
}

nlohmann::json commandToJson(const Command& c) {
  nlohmann::json j = {{"seq", c.seq},
                      {"kind", std::string(commandKindName(c.kind))},
                      {"status", std::string(commandStatusName(c.status))},
                      {"requested_t", c.requested_t},
                      {"t", c.t},
                      {"step", c.step}};
  for (const auto& [k, v] : c.detail.items()) j[k] = v;
  return j;
}

const Command& CommandLog::add(CommandKind kind, nlohmann::json detail, bool immediate,
                               std::uint64_t step, double t, double dt) {
  Command c;
  c.seq = entries_.size() + 1;
  c.kind = kind;
  c.requested_t = t;
  c.status = immediate ? CommandStatus::kApplied : CommandStatus::kQueued;
  // A queued change takes effect at the end of the next integration step (sim/simulation.hpp).
  c.step = immediate ? step : step + 1;
  c.t = immediate ? t : static_cast<double>(c.step) * dt;
  c.detail = std::move(detail);
  entries_.push_back(std::move(c));
  return entries_.back();
}

nlohmann::json CommandLog::toJson() const {
  nlohmann::json list = nlohmann::json::array();
  for (const auto& c : entries_) list.push_back(commandToJson(c));
  return list;
}

}  // namespace amsim::engine
