#include "server/engine/control_request_writer.hpp"

#include "server/engine/json_append.hpp"

namespace amsim::engine {

void writeControlRequest(std::string& out, std::string_view session_id, std::uint64_t seq, double t,
                         double Ts, const control::ControlInput& in) {
  out.reserve(out.size() + 4096);
  out += "{\"type\":\"control_request\",\"session\":\"";
  out += session_id;  // server-generated ids ([0-9a-f-]) need no escaping
  out += "\",\"seq\":";
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, seq);
  out.append(buf, r.ptr);
  out += ",\"t\":";
  appendJsonNumber(out, t);
  out += ",\"Ts\":";
  appendJsonNumber(out, Ts);
  appendJsonField(out, "xi", in.xi);
  appendJsonField(out, "xi_dot", in.xi_dot);
  appendJsonField(out, "xi_ref", in.ref.pos);
  appendJsonField(out, "xi_ref_dot", in.ref.vel);
  appendJsonField(out, "xi_ref_ddot", in.ref.acc);
  appendJsonField(out, "e", in.xi - in.ref.pos);
  appendJsonField(out, "e_dot", in.xi_dot - in.ref.vel);
  out += ",\"M0\":[";
  for (int i = 0; i < kDof; ++i) {
    if (i) out += ',';
    appendJsonArray(out, in.nominal.M.row(i).transpose());
  }
  out += ']';
  appendJsonField(out, "C0_xidot", in.nominal.C_xidot);
  appendJsonField(out, "G0", in.nominal.G);
  out += '}';
}

}  // namespace amsim::engine
