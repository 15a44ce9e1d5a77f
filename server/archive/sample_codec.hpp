// The archive's storage format for a chunk of consecutive samples of one run: per sample
// the step (uint64) and 1 + 8 m + 3 doubles (t, then xi, xi_dot, xi_ref, e, u, f_hat, f, s
// of m = 6 + n entries each, then c_hat), little-endian IEEE-754, packed without padding:
// 552 bytes a sample for the paper vehicle's 8 coordinates, 1,320 for 20. Raw doubles, so
// what is read back is bit-identical to what was simulated. m is stored with each chunk
// (sample_chunks.coordinates, schema version 7).
//
// Chunks of schema versions up to 6 say 0 there (kLegacyLayout): the paper vehicle's 8
// coordinates, packed the same way but in a blob sized at 616 bytes a sample (that
// version's codec counted 76 doubles for the 68 it wrote), so their last 64 bytes a sample
// are zeros. They are read as they are; new chunks are never written so. Changing this
// layout needs a schema migration (schema.cpp).
#pragma once

#include "sim/sample.hpp"

#include <cstddef>
#include <string>
#include <vector>

namespace amsim::archive {

// Doubles and bytes of one stored sample of a vehicle with `coordinates` coordinates.
constexpr std::size_t doublesPerSample(int coordinates) {
  return 1 + 8 * static_cast<std::size_t>(coordinates) + 3;
}
constexpr std::size_t bytesPerSample(int coordinates) { return 8 + 8 * doublesPerSample(coordinates); }
// The paper vehicle's: 68 doubles, 552 bytes.
inline constexpr std::size_t kDoublesPerSample = doublesPerSample(kDof);
inline constexpr std::size_t kBytesPerSample = bytesPerSample(kDof);
// The coordinate count a chunk of schema version 6 or earlier has on record, and the
// bytes a sample its blob was sized at.
inline constexpr int kLegacyLayout = 0;
inline constexpr std::size_t kLegacyBytesPerSample = 616;

// The coordinate count of a chunk's samples (their xi's size; the first sample's). Throws
// std::invalid_argument when a sample's vectors are not all of that size, or it is outside
// [1, kMaxCoordinates]: the chunk could not be read back.
int chunkCoordinates(const sim::Sample* samples, std::size_t n);
// `out` is resized to the chunk (no allocation when its capacity suffices).
void encodeSamples(const std::vector<sim::Sample>& samples, std::string& out);
void encodeSamples(const sim::Sample* samples, std::size_t n, std::string& out);
// Appends the chunk's samples, each vector sized `coordinates` (8 for kLegacyLayout).
// Throws std::runtime_error when the blob's size is not a whole number of samples of that
// layout, or the count is neither kLegacyLayout nor in [1, kMaxCoordinates].
void decodeSamples(const void* data, std::size_t bytes, int coordinates, std::vector<sim::Sample>& out);

}  // namespace amsim::archive
