#include "server/engine/control_request_writer.hpp"

#include "server/engine/binary_control_frame.hpp"
#include "server/engine/json_append.hpp"

namespace amsim::engine {

namespace {

// M0 row by row, at any size up to kMaxCoordinates (inline storage: no allocation).
using RowMajorMatN = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor, kMaxCoordinates,
                                   kMaxCoordinates>;

// Calls visit(bit, name, values, n) for each field of `fields`, in the request's order, with
// its doubles (row-major for M0; N = in.xi.size() per vector). e and e_dot are computed
// here, once, for both encodings.
template <class Visit>
void forEachField(double t, double Ts, const control::ControlInput& in, std::uint32_t fields, Visit&& visit) {
  const int coordinates = static_cast<int>(in.xi.size());
  const VecN e = in.xi - in.ref.pos;
  const VecN e_dot = in.xi_dot - in.ref.vel;
  // Eigen matrices are column-major: M0 goes out row by row.
  const RowMajorMatN M0 = in.nominal.M;
  const struct {
    std::uint32_t bit;
    const double* values;
  } all[] = {{kFieldT, &t},
             {kFieldTs, &Ts},
             {kFieldXi, in.xi.data()},
             {kFieldXiDot, in.xi_dot.data()},
             {kFieldXiRef, in.ref.pos.data()},
             {kFieldXiRefDot, in.ref.vel.data()},
             {kFieldXiRefDdot, in.ref.acc.data()},
             {kFieldE, e.data()},
             {kFieldEDot, e_dot.data()},
             {kFieldM0, M0.data()},
             {kFieldC0Xidot, in.nominal.C_xidot.data()},
             {kFieldG0, in.nominal.G.data()}};
  static_assert(std::size(all) == kRequestFields.size());
  for (std::size_t i = 0; i < kRequestFields.size(); ++i)
    if (fields & all[i].bit)
      visit(all[i].bit, kRequestFields[i].name, all[i].values, fieldDoubles(kRequestFields[i], coordinates));
}

void appendUnsigned(std::string& out, std::uint64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

}  // namespace

void writeControlRequest(std::string& out, std::string_view session_id, std::uint64_t seq, double t,
                         double Ts, const control::ControlInput& in, std::uint32_t fields) {
  // The longest a number prints is 24 characters, and its separator: a reused buffer grows
  // at most once, even for 20 coordinates.
  out.reserve(out.size() + 256 + 25 * static_cast<std::size_t>(requestDoubles(fields, static_cast<int>(in.xi.size()))));
  out += "{\"type\":\"control_request\",\"session\":\"";
  out += session_id;  // server-generated ids ([0-9a-f-]) need no escaping
  out += "\",\"seq\":";
  appendUnsigned(out, seq);
  forEachField(t, Ts, in, fields, [&](std::uint32_t bit, const char* name, const double* v, int n) {
    out += ",\"";
    out += name;
    out += "\":";
    if (n == 1) {
      appendJsonNumber(out, v[0]);
      return;
    }
    // M0 as N rows of N; the vectors as one array.
    const int row = bit == kFieldM0 ? static_cast<int>(in.xi.size()) : n;
    if (bit == kFieldM0) out += '[';
    for (int r = 0; r < n / row; ++r) {
      if (r) out += ',';
      out += '[';
      for (int i = 0; i < row; ++i) {
        if (i) out += ',';
        appendJsonNumber(out, v[r * row + i]);
      }
      out += ']';
    }
    if (bit == kFieldM0) out += ']';
  });
  out += '}';
}

void writeBinaryControlRequest(std::string& out, std::uint32_t link, std::uint64_t seq, double t, double Ts,
                               const control::ControlInput& in, std::uint32_t fields) {
  const int coordinates = static_cast<int>(in.xi.size());
  const int count = requestDoubles(fields, coordinates);
  BinaryControlHeader h;
  h.magic = kRequestMagic;
  h.version = binaryRequestVersion(coordinates);
  h.coordinates = static_cast<std::uint16_t>(coordinates);
  const std::size_t header = binaryHeaderSize(h.version);
  const std::size_t start = out.size();
  out.resize(start + header + 8 * static_cast<std::size_t>(count));
  char* p = out.data() + start;
  h.count = static_cast<std::uint16_t>(count);
  h.mask = fields & kAllRequestFields;
  h.link = link;
  h.seq = seq;
  writeBinaryControlHeader(p, h);
  p += header;
  forEachField(t, Ts, in, h.mask, [&](std::uint32_t, const char*, const double* v, int n) {
    for (int i = 0; i < n; ++i, p += 8) le::store(p, v[i]);
  });
}

void writeControlRequest(std::string& out, const ControlRequestFormat& format, std::string_view session_id,
                         std::uint64_t seq, double t, double Ts, const control::ControlInput& in) {
  if (format.encoding == ControlEncoding::kBinary)
    writeBinaryControlRequest(out, format.link, seq, t, Ts, in, format.fields);
  else
    writeControlRequest(out, session_id, seq, t, Ts, in, format.fields);
}

}  // namespace amsim::engine
