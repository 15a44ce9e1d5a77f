// The archive's storage format for a chunk of consecutive samples: per sample the step
// (uint64) and 77 doubles (t, xi, xi_dot, xi_ref, e, u, f_hat, f, s, c_hat), little-endian
// IEEE-754, packed without padding. Raw doubles, so what is read back is bit-identical to
// what was simulated. Changing this layout needs a schema migration (schema.cpp).
#pragma once

#include "sim/sample.hpp"

#include <cstddef>
#include <string>
#include <vector>

namespace amsim::archive {

inline constexpr std::size_t kDoublesPerSample = 1 + 9 * 8 + 3;
inline constexpr std::size_t kBytesPerSample = 8 + 8 * kDoublesPerSample;

void encodeSamples(const std::vector<sim::Sample>& samples, std::string& out);
void encodeSamples(const sim::Sample* samples, std::size_t n, std::string& out);
// Throws std::runtime_error when the blob's size is not a whole number of samples.
void decodeSamples(const void* data, std::size_t bytes, std::vector<sim::Sample>& out);

}  // namespace amsim::archive
