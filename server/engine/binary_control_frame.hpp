// The binary encoding of the control request and the control command (a WebSocket binary
// frame each), the compact alternative to their JSON text. Little-endian throughout:
//
//   offset  size  type      field
//        0     4  char[4]   magic: "AMRQ" (request) or "AMCM" (command)
//        4     2  uint16    version: 1
//        6     2  uint16    count: the float64 that follow
//        8     4  uint32    mask: which fields follow (request: bit i = kRequestFields[i];
//                           command: 1 = u)
//       12     4  uint32    link: the attachment (ControlRequestFormat::link); a command
//                           copies it from the request it answers
//       16     8  uint64    seq
//       24  8*count float64  the fields of the mask, in the JSON field order (M0 row-major)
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
inline constexpr std::uint16_t kBinaryControlVersion = 1;
inline constexpr std::size_t kBinaryHeaderSize = 24;
inline constexpr std::uint32_t kCommandFieldU = 1;  // the command's one field
inline constexpr std::size_t kBinaryCommandSize = kBinaryHeaderSize + 8 * kDof;

struct BinaryControlHeader {
  std::array<char, 4> magic{};
  std::uint16_t version = 0;
  std::uint16_t count = 0;
  std::uint32_t mask = 0;
  std::uint32_t link = 0;
  std::uint64_t seq = 0;
};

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

// Writes the 24 header bytes at `out`.
void writeBinaryControlHeader(char* out, const BinaryControlHeader& header);
// Reads them (no checks; `in` must hold kBinaryHeaderSize bytes).
BinaryControlHeader readBinaryControlHeader(const char* in);

// A command as a server reads it: link, seq and u. `count` is the number of float64 the
// frame carries as u; `u` holds them when count is 8 (else the caller reports the length).
struct BinaryCommand {
  std::uint32_t link = 0;
  std::uint64_t seq = 0;
  std::size_t count = 0;
  double u[kDof] = {};
};

// Decodes a command frame, allocating nothing when it is one. Throws amsim::Error
// (kInvalidInput) for a frame that is not: shorter than the header or of another length than
// its count says ("invalid_length", path ""), another magic ("invalid_value", "magic"), another
// version ("unsupported_version", "version"), another mask ("invalid_value", "mask"). The u
// values themselves (finite, 8 of them) are the session's to check, as for a JSON command.
BinaryCommand readBinaryCommand(std::string_view frame);

// Whether a binary WebSocket frame holds JSON text rather than a binary command: its first
// byte past JSON whitespace is '{', which no binary command's (the magic's 'A') is. Clients
// that send their JSON commands as binary frames (bytes, in Python's websockets) were read
// as JSON before the binary encoding existed, and still are.
bool holdsJsonText(std::string_view frame);

// The command frame answering request `seq` of attachment `link` (a client's side).
std::array<char, kBinaryCommandSize> binaryCommandFrame(std::uint32_t link, std::uint64_t seq, const double* u);

// The byte offset of field `bit` (a RequestFieldBit) in a request frame with field mask
// `mask`; nullopt when the mask leaves it out.
std::optional<std::size_t> requestFieldOffset(std::uint32_t mask, std::uint32_t bit);

}  // namespace amsim::engine
