// The settings of a control law outside the process (controller.external), as one table:
// each choice's names in enum order and the lockstep timeout's range and default. The
// scenario check, its JSON (both ways), the `/api/controllers` catalogue and a session's
// control status all read them here. The transports themselves live in the server.
#pragma once

#include <array>
#include <cmath>
#include <string_view>

namespace amsim::sim {

// The simulation hands each control instant's request to whoever drives it and takes u
// back (sim::Simulation's external mode).
enum class ControlTransport { kWebSocket, kDds };
enum class ControlSync {
  kLockstep,  // each control instant waits for the command answering it
  kLatest,    // never waits: the most recent command received is applied
};
enum class ControlTimeoutAction { kStop, kHold };

// The JSON names of each choice, indexed by the enum's value.
inline constexpr std::array<std::string_view, 2> kControlTransportNames = {"websocket", "dds"};
inline constexpr std::array<std::string_view, 2> kControlSyncNames = {"lockstep", "latest"};
inline constexpr std::array<std::string_view, 2> kControlTimeoutActionNames = {"stop", "hold"};

inline std::string_view controlChoiceName(ControlTransport v) { return kControlTransportNames[static_cast<int>(v)]; }
inline std::string_view controlChoiceName(ControlSync v) { return kControlSyncNames[static_cast<int>(v)]; }
inline std::string_view controlChoiceName(ControlTimeoutAction v) {
  return kControlTimeoutActionNames[static_cast<int>(v)];
}

// The wall seconds a lockstep instant may wait for its command: (0, kMaxControlTimeout].
inline constexpr double kDefaultControlTimeout = 5.0;
inline constexpr double kMaxControlTimeout = 3600.0;
inline bool isValidControlTimeout(double seconds) {
  return std::isfinite(seconds) && seconds > 0.0 && seconds <= kMaxControlTimeout;
}

struct ExternalControlSettings {
  ControlTransport transport = ControlTransport::kWebSocket;
  ControlSync sync = ControlSync::kLockstep;
  double timeout = kDefaultControlTimeout;  // wall s a lockstep instant waits for its command
  ControlTimeoutAction on_timeout = ControlTimeoutAction::kStop;
};

}  // namespace amsim::sim
