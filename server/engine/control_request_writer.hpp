// Writes the control request of one instant straight to its wire form (it is sent at every
// control instant of every external-controller session, so, like the telemetry frame, it
// builds no JSON tree): JSON text, or the binary layout of binary_control_frame.hpp, with
// the fields the controller asked for. JSON numbers use the shortest text that reads back
// to the same double and the binary frame carries the doubles themselves, so a controller
// sees exactly the values the built-in laws see either way.
#pragma once

#include "control/types.hpp"
#include "server/engine/control_request_format.hpp"

#include <cstdint>
#include <string>
#include <string_view>

namespace amsim::engine {

// {"type": "control_request", "session", "seq", then of "t", "Ts", "xi", "xi_dot", "xi_ref",
//  "xi_ref_dot", "xi_ref_ddot", "e", "e_dot", "M0": [[N] x N] (rows), "C0_xidot", "G0" those
//  in `fields` (a mask of kRequestFields; all by default)}, N = in.xi.size() (6 + n): every
//  vector has N numbers.
void writeControlRequest(std::string& out, std::string_view session_id, std::uint64_t seq, double t,
                         double Ts, const control::ControlInput& in, std::uint32_t fields = kAllRequestFields);
// The binary frame: header (magic "AMRQ", version 1 for 8 coordinates or 2 with N in the
// header, count, `fields`, `link`, seq), then the fields' float64 in the same order.
void writeBinaryControlRequest(std::string& out, std::uint32_t link, std::uint64_t seq, double t, double Ts,
                               const control::ControlInput& in, std::uint32_t fields = kAllRequestFields);
// Whichever `format` names.
void writeControlRequest(std::string& out, const ControlRequestFormat& format, std::string_view session_id,
                         std::uint64_t seq, double t, double Ts, const control::ControlInput& in);

}  // namespace amsim::engine
