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

struct RequestFieldInfo {
  const char* name;  // the JSON request's field name
  int doubles;       // how many float64 it holds (M0: 64, row-major)
};

// The request's data fields in the JSON request's order: the field mask's bits 0..11.
inline constexpr std::array<RequestFieldInfo, 12> kRequestFields = {{
    {"t", 1},
    {"Ts", 1},
    {"xi", 8},
    {"xi_dot", 8},
    {"xi_ref", 8},
    {"xi_ref_dot", 8},
    {"xi_ref_ddot", 8},
    {"e", 8},
    {"e_dot", 8},
    {"M0", 64},
    {"C0_xidot", 8},
    {"G0", 8},
}};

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
// How many float64 a request with these fields carries.
int requestDoubles(std::uint32_t mask);

}  // namespace amsim::engine
