#include "server/engine/binary_control_frame.hpp"

#include "server/engine/control_request_format.hpp"
#include "sim/core/error.hpp"

#include <stdexcept>

namespace amsim::engine {

void writeBinaryControlHeader(char* out, const BinaryControlHeader& header) {
  std::memcpy(out, header.magic.data(), 4);
  le::store(out + 4, header.version);
  le::store(out + 6, header.count);
  le::store(out + 8, header.mask);
  le::store(out + 12, header.link);
  le::store(out + 16, header.seq);
  if (header.version == kBinaryRequestVersionN) {
    le::store(out + 24, header.coordinates);
    std::memset(out + 26, 0, kBinaryHeaderSizeN - 26);
  }
}

BinaryControlHeader readBinaryControlHeader(const char* in) {
  BinaryControlHeader h;
  std::memcpy(h.magic.data(), in, 4);
  h.version = le::load<std::uint16_t>(in + 4);
  h.count = le::load<std::uint16_t>(in + 6);
  h.mask = le::load<std::uint32_t>(in + 8);
  h.link = le::load<std::uint32_t>(in + 12);
  h.seq = le::load<std::uint64_t>(in + 16);
  if (h.version == kBinaryControlVersion) h.coordinates = kDof;
  return h;
}

std::optional<BinaryControlHeader> readBinaryRequestHeader(std::string_view frame) {
  if (frame.size() < kBinaryHeaderSize) return std::nullopt;
  BinaryControlHeader h = readBinaryControlHeader(frame.data());
  if (frame.size() < binaryHeaderSize(h.version)) return std::nullopt;
  if (h.version == kBinaryRequestVersionN) h.coordinates = le::load<std::uint16_t>(frame.data() + 24);
  return h;
}

BinaryCommand readBinaryCommand(std::string_view frame) {
  if (frame.size() < kBinaryHeaderSize)
    throw fieldError("",
                     "a binary control command is a " + std::to_string(kBinaryHeaderSize) +
                         "-byte header, then u as one float64 per coordinate (" +
                         std::to_string(kBinaryCommandSize) + " bytes for 8 coordinates), got " +
                         std::to_string(frame.size()) + " bytes",
                     "invalid_length");
  const BinaryControlHeader h = readBinaryControlHeader(frame.data());
  if (h.magic != kCommandMagic) {
    const bool request = h.magic == kRequestMagic;
    throw fieldError("magic",
                     std::string("a binary control command starts with the magic \"AMCM\"") +
                         (request ? ", not a request's \"AMRQ\"" : ""),
                     "invalid_value");
  }
  if (h.version != kBinaryControlVersion)
    throw fieldError("version",
                     "binary control command version " + std::to_string(h.version) +
                         " is not supported: a command is version " + std::to_string(kBinaryControlVersion) +
                         " whatever the vehicle (its count is u's length)",
                     "unsupported_version");
  if (h.mask != kCommandFieldU)
    throw fieldError("mask", "a binary control command's mask is 1 (u), got " + std::to_string(h.mask), "invalid_value");
  const std::size_t expected = kBinaryHeaderSize + 8 * static_cast<std::size_t>(h.count);
  if (frame.size() != expected)
    throw fieldError("",
                     "the binary control command is " + std::to_string(frame.size()) + " bytes, but its count " +
                         std::to_string(h.count) + " makes it " + std::to_string(expected) + " (24 + 8 * count)",
                     "invalid_length");
  BinaryCommand c;
  c.link = h.link;
  c.seq = h.seq;
  c.count = h.count;
  if (c.count <= static_cast<std::size_t>(kMaxCoordinates))
    for (std::size_t i = 0; i < c.count; ++i) c.u[i] = le::load<double>(frame.data() + kBinaryHeaderSize + 8 * i);
  return c;
}

bool holdsJsonText(std::string_view frame) {
  const std::size_t first = frame.find_first_not_of(" \t\r\n");
  return first != std::string_view::npos && frame[first] == '{';
}

BinaryCommandFrame binaryCommandFrame(std::uint32_t link, std::uint64_t seq, const double* u, int count) {
  if (count < 0 || count > kMaxCoordinates)
    throw std::invalid_argument("binaryCommandFrame: " + std::to_string(count) + " values of u (at most " +
                                std::to_string(kMaxCoordinates) + ")");
  BinaryCommandFrame frame;
  BinaryControlHeader h;
  h.magic = kCommandMagic;
  h.version = kBinaryControlVersion;
  h.count = static_cast<std::uint16_t>(count);
  h.mask = kCommandFieldU;
  h.link = link;
  h.seq = seq;
  writeBinaryControlHeader(frame.bytes.data(), h);
  for (int i = 0; i < count; ++i) le::store(frame.bytes.data() + kBinaryHeaderSize + 8 * i, u[i]);
  frame.length = kBinaryHeaderSize + 8 * static_cast<std::size_t>(count);
  return frame;
}

std::optional<std::size_t> requestFieldOffset(std::uint32_t mask, std::uint32_t bit, int coordinates) {
  if (!(mask & bit)) return std::nullopt;
  std::size_t offset = binaryHeaderSize(binaryRequestVersion(coordinates));
  for (std::size_t i = 0; i < kRequestFields.size(); ++i) {
    const std::uint32_t b = 1u << i;
    if (b == bit) return offset;
    if (mask & b) offset += 8 * static_cast<std::size_t>(fieldDoubles(kRequestFields[i], coordinates));
  }
  return std::nullopt;
}

}  // namespace amsim::engine
