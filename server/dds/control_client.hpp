// The controller's end of external control over DDS (`amsim controller --transport dds`):
// reads one session's requests on amsim/control_request, answers each with the law's u on
// amsim/control_command, and follows amsim/session to learn when the session has ended.
#pragma once

#include "control/types.hpp"

#include <cstdint>
#include <functional>
#include <string>

namespace amsim::dds {

struct ControlClientOptions {
  int domain = 0;
  std::string profile_file;  // Fast DDS XML; "" = FASTRTPS_DEFAULT_PROFILES_FILE or defaults
  std::string session_id;
};

// One request as a law sees it.
struct ControlRequestView {
  std::uint64_t seq = 0;
  double t = 0, Ts = 0;
  control::ControlInput input;
};

// Answers every new request of the session (each seq once, in order: a request written
// again for a late joiner is not answered twice, since a stateful law must see each
// instant once) from a Fast DDS listener thread, and returns the session's final state
// ("finished", "failed", ...; "deleted" if its instances went away) once it has ended.
// Throws std::runtime_error when the participant or an endpoint cannot be created.
std::string runControlClient(const ControlClientOptions& options,
                             const std::function<Vec8(const ControlRequestView&)>& law);

}  // namespace amsim::dds
