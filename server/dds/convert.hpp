// Conversions between sim::Sample and the generated DDS types (keyed amsim:: types and their
// unkeyed ROS 2 mirrors share field names, hence templates), and from DDS types to the JSON
// lines that `amsim dds-echo` prints (same field names and array order as the HTTP API).
#pragma once

#include "control/types.hpp"
#include "sim/sample.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <string>

namespace amsim::dds {

template <std::size_t N, class Vec>
void copyTo(std::array<double, N>& out, const Vec& in) {
  for (std::size_t i = 0; i < N; ++i) out[i] = in[static_cast<Eigen::Index>(i)];
}

template <class StateType>
void fillState(StateType& out, const std::string& session_id, std::uint64_t seq,
               const sim::Sample& s) {
  out.session_id(session_id);
  out.seq(seq);
  out.t(s.t);
  copyTo(out.xi(), s.xi);
  copyTo(out.xi_dot(), s.xi_dot);
  copyTo(out.xi_ref(), s.xi_ref);
  copyTo(out.e(), s.e);
}

template <class TorqueType>
void fillTorque(TorqueType& out, const std::string& session_id, std::uint64_t seq,
                const sim::Sample& s) {
  out.session_id(session_id);
  out.seq(seq);
  out.t(s.t);
  copyTo(out.u(), s.u);
  copyTo(out.f_hat(), s.f_hat);
  copyTo(out.f(), s.f);
  copyTo(out.s(), s.s);
  copyTo(out.c_hat(), s.c_hat);
}

// The request of one control instant: the same values as the WebSocket control_request
// (engine/control_request_writer.cpp), M0 row-major.
template <class RequestType>
void fillControlRequest(RequestType& out, const std::string& session_id, std::uint64_t seq, double t,
                        double Ts, const control::ControlInput& in) {
  out.session_id(session_id);
  out.seq(seq);
  out.t(t);
  out.Ts(Ts);
  copyTo(out.xi(), in.xi);
  copyTo(out.xi_dot(), in.xi_dot);
  copyTo(out.xi_ref(), in.ref.pos);
  copyTo(out.xi_ref_dot(), in.ref.vel);
  copyTo(out.xi_ref_ddot(), in.ref.acc);
  copyTo(out.e(), in.xi - in.ref.pos);
  copyTo(out.e_dot(), in.xi_dot - in.ref.vel);
  for (int i = 0; i < kDof; ++i)
    for (int j = 0; j < kDof; ++j) out.M0()[static_cast<std::size_t>(kDof * i + j)] = in.nominal.M(i, j);
  copyTo(out.C0_xidot(), in.nominal.C_xidot);
  copyTo(out.G0(), in.nominal.G);
}

// What a controller rebuilds from a request: the ControlInput a built-in law sees.
template <class RequestType>
control::ControlInput controlInputOf(const RequestType& r) {
  auto vec = [](const std::array<double, 8>& a) { return VecN(Eigen::Map<const Vec8>(a.data())); };
  control::ControlInput in;
  in.xi = vec(r.xi());
  in.xi_dot = vec(r.xi_dot());
  in.ref.pos = vec(r.xi_ref());
  in.ref.vel = vec(r.xi_ref_dot());
  in.ref.acc = vec(r.xi_ref_ddot());
  for (int i = 0; i < kDof; ++i)
    for (int j = 0; j < kDof; ++j) in.nominal.M(i, j) = r.M0()[static_cast<std::size_t>(kDof * i + j)];
  in.nominal.C_xidot = vec(r.C0_xidot());
  in.nominal.G = vec(r.G0());
  return in;
}

template <class StateType>
nlohmann::ordered_json stateToJson(const StateType& in) {
  return {{"session_id", in.session_id()}, {"seq", in.seq()},       {"t", in.t()},
          {"xi", in.xi()},                 {"xi_dot", in.xi_dot()}, {"xi_ref", in.xi_ref()},
          {"e", in.e()}};
}

template <class TorqueType>
nlohmann::ordered_json torqueToJson(const TorqueType& in) {
  return {{"session_id", in.session_id()}, {"seq", in.seq()}, {"t", in.t()},
          {"u", in.u()},                   {"f_hat", in.f_hat()}, {"f", in.f()},
          {"s", in.s()},                   {"c_hat", in.c_hat()}};
}

// metrics_json is embedded as JSON when it parses, as null when empty.
template <class EventType>
nlohmann::ordered_json eventToJson(const EventType& in) {
  nlohmann::ordered_json metrics = nullptr;
  if (!in.metrics_json().empty()) {
    metrics = nlohmann::ordered_json::parse(in.metrics_json(), nullptr, /*allow_exceptions=*/false);
    if (metrics.is_discarded()) metrics = in.metrics_json();
  }
  return {{"session_id", in.session_id()}, {"seq", in.seq()},
          {"t", in.t()},                   {"state", in.state()},
          {"controller", in.controller()}, {"message", in.message()},
          {"metrics", metrics}};
}

}  // namespace amsim::dds
