// The session's side of an external control law: which instant awaits a command, what
// has arrived, what was applied (the applied-control log that replays the run) and the
// counters and round-trip times that GET /api/sessions/{id} shows as "controller_link".
// Plain state, guarded by the owning session's lock.
#pragma once

#include "control/types.hpp"
#include "server/engine/client_channel.hpp"
#include "server/engine/control_request_format.hpp"
#include "server/engine/lateness_histogram.hpp"
#include "sim/core/types.hpp"
#include "sim/scenario.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

namespace amsim::engine {

struct ControlLinkCounters {
  std::uint64_t requests = 0;   // control instants published
  std::uint64_t commands = 0;   // commands accepted
  std::uint64_t late = 0;       // latest mode: instants whose command had not arrived by the next
  std::uint64_t ignored = 0;    // commands for a seq that was not awaited
  std::uint64_t rejected = 0;   // non-finite or wrong-length u
  std::uint64_t timeouts = 0;   // lockstep instants whose command did not come in time
  std::uint64_t connects = 0;   // controller connections accepted
};

struct ControlLink {
  using Clock = std::chrono::steady_clock;

  // `coordinates`: the vehicle's (6 + n), the size of every u held here.
  ControlLink(const sim::ExternalControlSettings& settings, int coordinates)
      : settings(settings), latest_u(VecN::Zero(coordinates)), last_u(VecN::Zero(coordinates)) {}

  sim::ExternalControlSettings settings;
  std::shared_ptr<ClientChannel> controller;  // the attached WebSocket controller, if any
  ControlRequestFormat controller_format;     // how it asked its requests to be written
  bool dds_matched = false;  // transport "dds": a reader of amsim/control_request is matched
  ControlLinkCounters counters;
  LatenessHistogram round_trip;  // request published -> command applied (s)

  // The instant awaiting its command (lockstep) or last published (latest).
  bool request_open = false;     // a request for `awaited` was published
  std::uint64_t awaited = 0;
  Clock::time_point requested_at{};
  Clock::time_point written_at{};  // DDS: when the pending request was last written
  Frame pending_request;         // sent again when a controller (re)connects (WebSocket)
  // Buffers the requests are rendered into, reused once nobody holds them any more (the
  // client's queue and socket let go of a request once it is written), so that a
  // request allocates nothing after the first few instants.
  std::array<std::shared_ptr<std::string>, 4> request_buffers;
  // The pending request's content: written again when a new DDS reader matches, and
  // rewritten in the format of a WebSocket controller that (re)connects.
  double pending_t = 0, pending_Ts = 0;
  control::ControlInput pending_input;
  std::optional<VecN> answer;    // lockstep: the command for `awaited`, once it came

  // Latest mode: the newest command received.
  bool have_latest = false;
  std::uint64_t latest_seq = 0;
  VecN latest_u;
  Clock::time_point latest_received_at{};

  VecN last_u;  // the last applied u (held on timeout, or until a command comes)

  bool connected() const { return dds_matched || (controller && !controller->closed()); }
  // {"transport", "sync", "connected", "waiting", "requests", "commands", "late", "ignored",
  //  "rejected", "timeouts", "connects", "applied", "round_trip": {"p50", "p99", "max", "count"}}
  nlohmann::json toJson(bool waiting, std::size_t applied) const;
};

}  // namespace amsim::engine
