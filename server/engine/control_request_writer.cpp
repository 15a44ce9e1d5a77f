#include "server/engine/control_request_writer.hpp"

#include <charconv>
#include <cmath>

namespace amsim::engine {

namespace {

void number(std::string& out, double x) {
  if (!std::isfinite(x)) {
    out += "null";
    return;
  }
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  out.append(buf, r.ptr);
}

void vec(std::string& out, const Vec8& v) {
  out += '[';
  for (int i = 0; i < kDof; ++i) {
    if (i) out += ',';
    number(out, v[i]);
  }
  out += ']';
}

void field(std::string& out, const char* key, const Vec8& v) {
  out += ",\"";
  out += key;
  out += "\":";
  vec(out, v);
}

}  // namespace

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
  number(out, t);
  out += ",\"Ts\":";
  number(out, Ts);
  field(out, "xi", in.xi);
  field(out, "xi_dot", in.xi_dot);
  field(out, "xi_ref", in.ref.pos);
  field(out, "xi_ref_dot", in.ref.vel);
  field(out, "xi_ref_ddot", in.ref.acc);
  field(out, "e", in.xi - in.ref.pos);
  field(out, "e_dot", in.xi_dot - in.ref.vel);
  out += ",\"M0\":[";
  for (int i = 0; i < kDof; ++i) {
    if (i) out += ',';
    vec(out, in.nominal.M.row(i).transpose());
  }
  out += ']';
  field(out, "C0_xidot", in.nominal.C_xidot);
  field(out, "G0", in.nominal.G);
  out += '}';
}

}  // namespace amsim::engine
