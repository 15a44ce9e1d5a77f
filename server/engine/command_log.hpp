// What a session was told to do, in order, with the sim time each took effect at: the log
// that, with the scenario, replays a run bit for bit. Gain and disturbance changes are
// queued and take effect at the end of the next step; pause, resume and stop at once.
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

namespace amsim::engine {

enum class CommandKind { kGains, kDisturbance, kPause, kResume, kStop };
enum class CommandStatus { kQueued, kApplied, kDiscarded };

// The names the API and the archive use ("gains", "applied", ...).
std::string_view commandKindName(CommandKind kind);
std::string_view commandStatusName(CommandStatus status);
std::optional<CommandKind> commandKindFromName(std::string_view name);

struct Command {
  std::uint64_t seq = 0;  // 1, 2, ... in the order received
  CommandKind kind = CommandKind::kGains;
  double requested_t = 0.0;  // sim time when it was received
  CommandStatus status = CommandStatus::kQueued;
  double t = 0.0;  // sim time it took effect at (or will, while queued)
  std::uint64_t step = 0;
  nlohmann::json detail;  // patch + resulting gains, or the disturbance terms
};

// {"seq", "kind", "status", "requested_t", "t", "step", <detail fields>}
nlohmann::json commandToJson(const Command& c);

class CommandLog {
 public:
  // Logs a command received at (step, t). An immediate one is applied there; a queued one
  // takes effect at step + 1, t = (step + 1) dt.
  const Command& add(CommandKind kind, nlohmann::json detail, bool immediate, std::uint64_t step,
                     double t, double dt);
  // Marks the queued commands of `kind` applied at (step, t); calls `changed` with each.
  template <class OnChange>
  void markApplied(CommandKind kind, std::uint64_t step, double t, OnChange&& changed) {
    for (auto& c : entries_) {
      if (c.kind != kind || c.status != CommandStatus::kQueued) continue;
      c.status = CommandStatus::kApplied;
      c.t = t;
      c.step = step;
      changed(c);
    }
  }
  // A run that ended never applies what was still queued.
  template <class OnChange>
  void discardQueued(OnChange&& changed) {
    for (auto& c : entries_) {
      if (c.status != CommandStatus::kQueued) continue;
      c.status = CommandStatus::kDiscarded;
      changed(c);
    }
  }

  std::size_t size() const { return entries_.size(); }
  // Every entry as commandToJson gives it, in order.
  nlohmann::json toJson() const;

 private:
  std::vector<Command> entries_;
};

}  // namespace amsim::engine
