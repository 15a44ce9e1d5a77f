// Conversions between sim::Sample and the generated DDS types (keyed amsim:: types and their
// unkeyed ROS 2 mirrors share field names, hence templates), and from DDS types to the JSON
// lines that `amsim dds-echo` prints (same field names and array order as the HTTP API).
// Version 1 types hold exactly 8 coordinates; version 2 types (amsim::v2) hold 6 + n in
// bounded sequences. Samples are read through .size() and [i] only, so these compile for
// fixed 8-vectors and for vectors sized at run time alike.
#pragma once

#include "control/types.hpp"
#include "server/dds/vehicle.hpp"
#include "sim/sample.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace amsim::dds {

// The coordinates of a version 1 type (double xi[8]).
inline constexpr std::size_t kV1Coordinates = 8;
// The bound of a v2 M0 (sequence<double, 400>): a full (6 + 14)^2 matrix.
inline constexpr std::size_t kV2MaxMatrixElements = kV2MaxCoordinates * kV2MaxCoordinates;

// Whether a sample can go on the version 1 topics: every vector has 8 elements.
template <class SampleT>
bool fitsV1(const SampleT& s) {
  for (std::size_t n : {static_cast<std::size_t>(s.xi.size()), static_cast<std::size_t>(s.xi_dot.size()),
                        static_cast<std::size_t>(s.xi_ref.size()), static_cast<std::size_t>(s.e.size()),
                        static_cast<std::size_t>(s.u.size()), static_cast<std::size_t>(s.f_hat.size()),
                        static_cast<std::size_t>(s.f.size()), static_cast<std::size_t>(s.s.size())}) {
    if (n != kV1Coordinates) return false;
  }
  return true;
}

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

// ---- Version 2 -------------------------------------------------------------------------

// Copies a vector of any run-time size into a bounded sequence. The sequence's capacity is
// kept (resize within capacity does not allocate), so a reused sample allocates nothing once
// reserved (reserveV2). The bound is checked at compile time: the generated serializer does
// not check it, and a reader would reject a longer sequence.
template <class Vec>
void copyToSequence(std::vector<double>& out, const Vec& in) {
  static_assert(Vec::MaxSizeAtCompileTime != Eigen::Dynamic &&
                    static_cast<std::size_t>(Vec::MaxSizeAtCompileTime) <= kV2MaxCoordinates,
                "a v2 vector holds at most kV2MaxCoordinates elements");
  const auto n = static_cast<std::size_t>(in.size());
  out.resize(n);
  for (std::size_t i = 0; i < n; ++i) out[i] = in[static_cast<Eigen::Index>(i)];
}

// Reserves every sequence of a reused v2 sample at its bound, once, so that filling it for
// any session never allocates.
template <class StateType>
void reserveStateV2(StateType& out) {
  for (auto* v : {&out.xi(), &out.xi_dot(), &out.xi_ref(), &out.e()}) v->reserve(kV2MaxCoordinates);
}
template <class TorqueType>
void reserveTorqueV2(TorqueType& out) {
  for (auto* v : {&out.u(), &out.f_hat(), &out.f(), &out.s()}) v->reserve(kV2MaxCoordinates);
}
template <class RequestType>
void reserveControlRequestV2(RequestType& out) {
  for (auto* v : {&out.xi(), &out.xi_dot(), &out.xi_ref(), &out.xi_ref_dot(), &out.xi_ref_ddot(), &out.e(),
                  &out.e_dot(), &out.C0_xidot(), &out.G0()}) {
    v->reserve(kV2MaxCoordinates);
  }
  out.M0().reserve(kV2MaxMatrixElements);
}

// SampleT: sim::Sample, or anything with its fields (the unit tests use a 20-coordinate one).
template <class StateType, class SampleT>
void fillStateV2(StateType& out, const std::string& session_id, std::uint64_t seq, const SampleT& s) {
  out.session_id(session_id);
  out.seq(seq);
  out.t(s.t);
  copyToSequence(out.xi(), s.xi);
  copyToSequence(out.xi_dot(), s.xi_dot);
  copyToSequence(out.xi_ref(), s.xi_ref);
  copyToSequence(out.e(), s.e);
}

template <class TorqueType, class SampleT>
void fillTorqueV2(TorqueType& out, const std::string& session_id, std::uint64_t seq, const SampleT& s) {
  out.session_id(session_id);
  out.seq(seq);
  out.t(s.t);
  copyToSequence(out.u(), s.u);
  copyToSequence(out.f_hat(), s.f_hat);
  copyToSequence(out.f(), s.f);
  copyToSequence(out.s(), s.s);
  copyTo(out.c_hat(), s.c_hat);
}

// InputT: control::ControlInput or anything with its fields. M0 row-major, N = xi's size.
template <class RequestType, class InputT>
void fillControlRequestV2(RequestType& out, const std::string& session_id, std::uint64_t seq, double t,
                          double Ts, const InputT& in) {
  out.session_id(session_id);
  out.seq(seq);
  out.t(t);
  out.Ts(Ts);
  copyToSequence(out.xi(), in.xi);
  copyToSequence(out.xi_dot(), in.xi_dot);
  copyToSequence(out.xi_ref(), in.ref.pos);
  copyToSequence(out.xi_ref_dot(), in.ref.vel);
  copyToSequence(out.xi_ref_ddot(), in.ref.acc);
  copyToSequence(out.e(), in.xi - in.ref.pos);
  copyToSequence(out.e_dot(), in.xi_dot - in.ref.vel);
  using Matrix = std::decay_t<decltype(in.nominal.M)>;
  static_assert(Matrix::MaxSizeAtCompileTime != Eigen::Dynamic &&
                    static_cast<std::size_t>(Matrix::MaxSizeAtCompileTime) <= kV2MaxMatrixElements,
                "a v2 M0 holds at most kV2MaxMatrixElements elements");
  const auto rows = static_cast<std::size_t>(in.nominal.M.rows());
  const auto cols = static_cast<std::size_t>(in.nominal.M.cols());
  out.M0().resize(rows * cols);
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t j = 0; j < cols; ++j)
      out.M0()[cols * i + j] = in.nominal.M(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j));
  copyToSequence(out.C0_xidot(), in.nominal.C_xidot);
  copyToSequence(out.G0(), in.nominal.G);
}

// What a controller rebuilds from a v2 request: the ControlInput a built-in law sees, sized
// N = xi's length. nullopt (with `why` set) for a request that is not consistent: N not in
// [1, kV2MaxCoordinates], another vector of another length, or M0 not N * N elements.
// Allocates nothing (ControlInput's vectors are stored inline), so `why` is a fixed text.
template <class RequestType>
std::optional<control::ControlInput> controlInputOfV2(const RequestType& r, const char*& why) {
  const std::size_t n = r.xi().size();
  if (n == 0 || n > kV2MaxCoordinates) {
    why = "xi has no element or more than 20";
    return std::nullopt;
  }
  for (const auto* v : {&r.xi_dot(), &r.xi_ref(), &r.xi_ref_dot(), &r.xi_ref_ddot(), &r.C0_xidot(), &r.G0()}) {
    if (v->size() != n) {
      why = "a vector's length differs from xi's";
      return std::nullopt;
    }
  }
  if (r.M0().size() != n * n) {
    why = "M0 is not N x N elements (N = xi's length)";
    return std::nullopt;
  }
  const auto N = static_cast<Eigen::Index>(n);
  auto vec = [N](const std::vector<double>& a) { return VecN(Eigen::Map<const VecN>(a.data(), N)); };
  control::ControlInput in;
  in.xi = vec(r.xi());
  in.xi_dot = vec(r.xi_dot());
  in.ref.pos = vec(r.xi_ref());
  in.ref.vel = vec(r.xi_ref_dot());
  in.ref.acc = vec(r.xi_ref_ddot());
  in.nominal.M.resize(N, N);
  for (Eigen::Index i = 0; i < N; ++i)
    for (Eigen::Index j = 0; j < N; ++j) in.nominal.M(i, j) = r.M0()[static_cast<std::size_t>(N * i + j)];
  in.nominal.C_xidot = vec(r.C0_xidot());
  in.nominal.G = vec(r.G0());
  return in;
}

// The vehicle sample of a session (names and units already checked by validateVehicle).
// Once per session, so the allocation of its sequences does not matter.
template <class VehicleType>
void fillVehicle(VehicleType& out, const std::string& session_id, const VehicleDescription& vehicle) {
  out.session_id(session_id);
  out.names().assign(vehicle.names.begin(), vehicle.names.end());
  out.units().assign(vehicle.units.begin(), vehicle.units.end());
}

// ---- JSON lines (amsim dds-echo) -------------------------------------------------------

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
