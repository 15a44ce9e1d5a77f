// JSON text written straight into a string, for the hot paths that serialize on a
// simulation worker (telemetry frames, control requests) without building a JSON tree.
// Numbers use the shortest text that reads back to the same double; non-finite become null,
// as nlohmann::json prints them. -0.0 is written "-0.0": the shortest "-0" is an integer
// token, which parsers that keep integers apart (nlohmann::json, Python's json) read as 0,
// losing the sign bit that the binary control encoding and JavaScript keep.
#pragma once

#include <charconv>
#include <cmath>
#include <string>

namespace amsim::engine {

inline void appendJsonNumber(std::string& out, double x) {
  if (!std::isfinite(x)) {
    out += "null";
    return;
  }
  if (x == 0.0 && std::signbit(x)) {
    out += "-0.0";
    return;
  }
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  out.append(buf, r.ptr);
}

// [v0,v1,...] for a fixed-size Eigen vector.
template <class Vec>
void appendJsonArray(std::string& out, const Vec& v) {
  out += '[';
  for (int i = 0; i < v.size(); ++i) {
    if (i) out += ',';
    appendJsonNumber(out, v[i]);
  }
  out += ']';
}

// ,"key":[...]: a further member of an object being written.
template <class Vec>
void appendJsonField(std::string& out, const char* key, const Vec& v) {
  out += ",\"";
  out += key;
  out += "\":";
  appendJsonArray(out, v);
}

}  // namespace amsim::engine
