// The controller's end of external control over DDS (`amsim controller --transport dds`):
// reads the requests of one or more sessions on amsim/control_request (v1, 8 coordinates)
// and amsim/v2/control_request (any vehicle's 6 + n), answers each with that session's law's
// u on the command topic of the same version, and follows amsim/session to learn when the
// sessions have ended. One participant serves them all, as a test rig on another
// computer would drive many simulated vehicles.
#pragma once

#include "control/types.hpp"

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace amsim::dds {

struct ControlClientOptions {
  int domain = 0;
  std::string profile_file;  // Fast DDS XML; "" = FASTRTPS_DEFAULT_PROFILES_FILE or defaults
  std::vector<std::string> session_ids;
};

// One request as a law sees it (its vectors sized 6 + n, as the session's vehicle).
struct ControlRequestView {
  std::uint64_t seq = 0;
  double t = 0, Ts = 0;
  control::ControlInput input;
};

// The law of session `session_ids[index]`.
using SessionLaw = std::function<VecN(std::size_t index, const ControlRequestView&)>;

// Answers every new request of each session (each seq once, in order: a request written
// again for a late joiner is not answered twice, since a stateful law must see each
// instant once) from a Fast DDS listener thread, and returns each session's final state
// ("finished", "failed", ...; "deleted" if its instances went away), in the order of
// `session_ids`, once all have ended. Throws amsim::Error (missing_field, path "session")
// when `session_ids` is empty, and of kind kUnavailable (dds_unavailable) when the participant
// or an endpoint cannot be created.
std::vector<std::string> runControlClient(const ControlClientOptions& options, const SessionLaw& law);

}  // namespace amsim::dds
