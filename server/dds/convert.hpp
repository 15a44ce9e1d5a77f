// Conversions between sim::Sample and the generated DDS types (keyed amsim:: types and their
// unkeyed ROS 2 mirrors share field names, hence templates), and from DDS types to the JSON
// lines that `amsim dds-echo` prints (same field names and array order as the HTTP API).
#pragma once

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
