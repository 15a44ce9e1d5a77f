// Writes the control request of one instant straight to text (it is sent at every control
// instant of every external-controller session, so, like the telemetry frame, it builds no
// JSON tree). Numbers use the shortest text that reads back to the same double, so a
// controller that parses them sees exactly the values the built-in laws see.
#pragma once

#include "control/types.hpp"

#include <cstdint>
#include <string>
#include <string_view>

namespace amsim::engine {

// {"type": "control_request", "session", "seq", "t", "Ts", "xi", "xi_dot", "xi_ref",
//  "xi_ref_dot", "xi_ref_ddot", "e", "e_dot", "M0": [[8] x 8] (rows), "C0_xidot", "G0"}
void writeControlRequest(std::string& out, std::string_view session_id, std::uint64_t seq, double t,
                         double Ts, const control::ControlInput& in);

}  // namespace amsim::engine
