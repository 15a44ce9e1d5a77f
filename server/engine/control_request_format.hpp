// What a WebSocket controller asked its control requests to look like when it attached:
// the encoding (the JSON text of docs/external-control.md, the reference, or the compact
// binary layout of binary_control_frame.hpp) and which of the request's data fields it
// wants. The fields are numbered in the JSON request's order; bit i of a field mask stands
// for kRequestFields[i], in JSON and binary alike. The envelope ("type", "session", "seq")
// is always sent.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace amsim::engine {

enum class ControlEncoding { kJson, kBinary };

// What a field holds, and so how many float64 it is for a vehicle of N coordinates
// (6 + n): one, N (one per coordinate) or N * N (M0, row-major).
enum class RequestFieldShape { kScalar, kVector, kMatrix };

struct RequestFieldInfo {
  const char* name;  // the JSON request's field name
  RequestFieldShape shape;
};

// The request's data fields in the JSON request's order: the field mask's bits 0..11.
inline constexpr std::array<RequestFieldInfo, 12> kRequestFields = {{
    {"t", RequestFieldShape::kScalar},
    {"Ts", RequestFieldShape::kScalar},
    {"xi", RequestFieldShape::kVector},
    {"xi_dot", RequestFieldShape::kVector},
    {"xi_ref", RequestFieldShape::kVector},
    {"xi_ref_dot", RequestFieldShape::kVector},
    {"xi_ref_ddot", RequestFieldShape::kVector},
    {"e", RequestFieldShape::kVector},
    {"e_dot", RequestFieldShape::kVector},
    {"M0", RequestFieldShape::kMatrix},
    {"C0_xidot", RequestFieldShape::kVector},
    {"G0", RequestFieldShape::kVector},
}};

// How many float64 a field holds for a vehicle of `coordinates` coordinates.
constexpr int fieldDoubles(const RequestFieldInfo& field, int coordinates) {
  switch (field.shape) {
    case RequestFieldShape::kScalar: return 1;
    case RequestFieldShape::kVector: return coordinates;
    case RequestFieldShape::kMatrix: return coordinates * coordinates;
  }
  return 0;
}

// Bit of each field in a mask, by name for the writers.
enum RequestFieldBit : std::uint32_t {
  kFieldT = 1u << 0,
  kFieldTs = 1u << 1,
  kFieldXi = 1u << 2,
  kFieldXiDot = 1u << 3,
  kFieldXiRef = 1u << 4,
  kFieldXiRefDot = 1u << 5,
  kFieldXiRefDdot = 1u << 6,
  kFieldE = 1u << 7,
  kFieldEDot = 1u << 8,
  kFieldM0 = 1u << 9,
  kFieldC0Xidot = 1u << 10,
  kFieldG0 = 1u << 11,
};
inline constexpr std::uint32_t kAllRequestFields = (1u << kRequestFields.size()) - 1;

struct ControlRequestFormat {
  ControlEncoding encoding = ControlEncoding::kJson;
  std::uint32_t fields = kAllRequestFields;
  // Which attachment of its socket this is, carried in every binary request and copied into
  // the binary commands that answer it: 0 on the controller socket, the number the
  // control_attach reply gives on /api/ws (where one socket may control several sessions).
  std::uint32_t link = 0;
};

// "json" or "binary"; throws amsim::Error (invalid_value, at `path`) naming the value.
ControlEncoding controlEncodingFromName(std::string_view name, const std::string& path);
const char* controlEncodingName(ControlEncoding encoding);

// The mask of a field list. `names` are the JSON request's field names; "type", "session"
// and "seq" are accepted and change nothing (they are always sent). Throws amsim::Error:
// "unknown_field" naming the name (path `path` + ".N" for the Nth, or `path` itself when
// `indexed_paths` is false), "invalid_value" for an empty list.
std::uint32_t requestFieldMask(const std::vector<std::string>& names, const std::string& path,
                               bool indexed_paths);
// The same from a comma-separated list, as in ?fields=xi,xi_dot,M0 (path: the parameter).
std::uint32_t requestFieldMaskFromList(std::string_view list, const std::string& path);
// The names of a mask's fields, in the request's order.
std::vector<std::string> requestFieldNames(std::uint32_t mask);
// How many float64 a request with these fields carries for a vehicle of `coordinates`
// coordinates (138 for all fields and the paper's 8).
int requestDoubles(std::uint32_t mask, int coordinates);

}  // namespace amsim::engine
