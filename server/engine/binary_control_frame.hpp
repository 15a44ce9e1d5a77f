// The binary encoding of the control request and the control command (a WebSocket binary
// frame each), the compact alternative to their JSON text. Little-endian throughout:
//
//   offset  size  type      field
//        0     4  char[4]   magic: "AMRQ" (request) or "AMCM" (command)
//        4     2  uint16    version: 1, or 2 for a request of a vehicle that has not 8
//                           coordinates
//        6     2  uint16    count: the float64 that follow the header
//        8     4  uint32    mask: which fields follow (request: bit i = kRequestFields[i];
//                           command: 1 = u)
//       12     4  uint32    link: the attachment (ControlRequestFormat::link); a command
//                           copies it from the request it answers
//       16     8  uint64    seq
//   version 2 only:
//       24     2  uint16    coordinates: N = 6 + n, the length of every vector (M0: N * N)
//       26     6            zero (so the doubles stay 8-byte aligned within the frame)
//   24 (v1) / 32 (v2)  8*count float64  the fields of the mask, in the JSON field order
//                                        (M0 row-major)
//
// Version 1 is the paper vehicle's 8 coordinates, byte for byte the layout clients were
// written against; a request of any other vehicle is version 2, so that a client that only
// knows 8 coordinates refuses it (it checks the version) instead of misreading it. A command
// is version 1 for every vehicle: its count is u's length, which says everything.
//
// The doubles are the ones the JSON text spells (which reads back to the same bits), so
// both encodings hand a law exactly the values the built-in laws see.
#pragma once

#include "sim/core/types.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>

namespace amsim::engine {

inline constexpr std::array<char, 4> kRequestMagic = {'A', 'M', 'R', 'Q'};
inline constexpr std::array<char, 4> kCommandMagic = {'A', 'M', 'C', 'M'};
// Every command, and the request of an 8-coordinate vehicle.
inline constexpr std::uint16_t kBinaryControlVersion = 1;
// The request of a vehicle of any other coordinate count (its header says the count).
inline constexpr std::uint16_t kBinaryRequestVersionN = 2;
inline constexpr std::size_t kBinaryHeaderSize = 24;
inline constexpr std::size_t kBinaryHeaderSizeN = 32;  // version 2
inline constexpr std::uint32_t kCommandFieldU = 1;  // the command's one field
// The paper vehicle's command (8 float64), and the longest any vehicle's can be.
inline constexpr std::size_t kBinaryCommandSize = kBinaryHeaderSize + 8 * kDof;
inline constexpr std::size_t kMaxBinaryCommandSize = kBinaryHeaderSize + 8 * kMaxCoordinates;

struct BinaryControlHeader {
  std::array<char, 4> magic{};
  std::uint16_t version = 0;
  std::uint16_t count = 0;
  std::uint32_t mask = 0;
  std::uint32_t link = 0;
  std::uint64_t seq = 0;
  std::uint16_t coordinates = 0;  // version 2 only (written and read at offset 24)
};

// A request's version and header size for a vehicle of `coordinates` coordinates.
constexpr std::uint16_t binaryRequestVersion(int coordinates) {
  return coordinates == kDof ? kBinaryControlVersion : kBinaryRequestVersionN;
}
constexpr std::size_t binaryHeaderSize(std::uint16_t version) {
  return version == kBinaryRequestVersionN ? kBinaryHeaderSizeN : kBinaryHeaderSize;
}

// Little-endian stores and loads at any alignment (a frame's bytes need not be aligned).
namespace le {
// (memcpy rather than std::bit_cast: the fuzz build's clang with this libstdc++ has none.)
template <class T>
using Bits = std::conditional_t<sizeof(T) == 2, std::uint16_t, std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>;
template <class T>
void store(char* out, T value) {
  static_assert(std::is_trivially_copyable_v<T> && (sizeof(T) == 2 || sizeof(T) == 4 || sizeof(T) == 8));
  Bits<T> bits;
  std::memcpy(&bits, &value, sizeof(T));
  for (std::size_t i = 0; i < sizeof(T); ++i) out[i] = static_cast<char>((bits >> (8 * i)) & 0xff);
}
template <class T>
T load(const char* in) {
  static_assert(std::is_trivially_copyable_v<T> && (sizeof(T) == 2 || sizeof(T) == 4 || sizeof(T) == 8));
  Bits<T> bits = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) bits |= static_cast<Bits<T>>(static_cast<unsigned char>(in[i])) << (8 * i);
  T value;
  std::memcpy(&value, &bits, sizeof(T));
  return value;
}
}  // namespace le

// Writes the header at `out`: 24 bytes, or 32 for version 2 (binaryHeaderSize).
void writeBinaryControlHeader(char* out, const BinaryControlHeader& header);
// Reads the 24 bytes every version has (no checks; `in` must hold kBinaryHeaderSize bytes);
// `coordinates` is 8 for version 1 and left 0 otherwise (readBinaryRequestHeader reads it).
BinaryControlHeader readBinaryControlHeader(const char* in);
// A request's whole header: version 2's coordinates too. nullopt when the frame is shorter
// than its version's header.
std::optional<BinaryControlHeader> readBinaryRequestHeader(std::string_view frame);

// A command as a server reads it: link, seq and u. `count` is the number of float64 the
// frame carries as u; `u` holds them when count is at most kMaxCoordinates (else the caller
// reports the length).
struct BinaryCommand {
  std::uint32_t link = 0;
  std::uint64_t seq = 0;
  std::size_t count = 0;
  double u[kMaxCoordinates] = {};
};

// Decodes a command frame, allocating nothing when it is one. Throws amsim::Error
// (kInvalidInput) for a frame that is not: shorter than the header or of another length than
// its count says ("invalid_length", path ""), another magic ("invalid_value", "magic"), another
// version ("unsupported_version", "version"), another mask ("invalid_value", "mask"). The u
// values themselves (finite, one per coordinate of the session's vehicle) are the session's
// to check, as for a JSON command.
BinaryCommand readBinaryCommand(std::string_view frame);

// Whether a binary WebSocket frame holds JSON text rather than a binary command: its first
// byte past JSON whitespace is '{', which no binary command's (the magic's 'A') is. Clients
// that send their JSON commands as binary frames (bytes, in Python's websockets) were read
// as JSON before the binary encoding existed, and still are.
bool holdsJsonText(std::string_view frame);

// A command frame, built in place (a client answers every instant with one).
struct BinaryCommandFrame {
  std::array<char, kMaxBinaryCommandSize> bytes{};
  std::size_t length = 0;  // of bytes, in use
  const char* data() const { return bytes.data(); }
  std::size_t size() const { return length; }
};

// The command frame answering request `seq` of attachment `link` with the `count` values
// of u (a client's side; count in [0, kMaxCoordinates], else std::invalid_argument).
BinaryCommandFrame binaryCommandFrame(std::uint32_t link, std::uint64_t seq, const double* u, int count);

// The byte offset of field `bit` (a RequestFieldBit) in the request frame of a vehicle of
// `coordinates` coordinates with field mask `mask` (its header included); nullopt when the
// mask leaves it out.
std::optional<std::size_t> requestFieldOffset(std::uint32_t mask, std::uint32_t bit, int coordinates);

}  // namespace amsim::engine
