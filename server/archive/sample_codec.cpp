#include "server/archive/sample_codec.hpp"

#include <bit>
#include <span>
#include <cstring>
#include <stdexcept>

namespace amsim::archive {

static_assert(std::endian::native == std::endian::little,
              "the archive stores little-endian values; add byte swapping for this platform");

namespace {

// The doubles of a sample in storage order (S is Sample or const Sample), each vector of
// `m` entries.
template <class S, class Visit>
void forEachField(S& s, int m, Visit&& visit) {
  visit(&s.t, 1);
  for (auto* v : {&s.xi, &s.xi_dot, &s.xi_ref, &s.e, &s.u, &s.f_hat, &s.f, &s.s})
    visit(v->data(), static_cast<std::size_t>(m));
  visit(s.c_hat.data(), 3);
}

bool validCount(int m) { return m >= 1 && m <= kMaxCoordinates; }

}  // namespace

int chunkCoordinates(const sim::Sample* samples, std::size_t n) {
  if (n == 0) return kDof;
  const auto m = samples[0].xi.size();
  if (!validCount(static_cast<int>(m)))
    throw std::invalid_argument("a sample has " + std::to_string(m) + " coordinates (1 to " +
                                std::to_string(kMaxCoordinates) + " can be archived)");
  for (const sim::Sample& s : std::span(samples, n))
    for (const auto* v : {&s.xi, &s.xi_dot, &s.xi_ref, &s.e, &s.u, &s.f_hat, &s.f, &s.s})
      if (v->size() != m)
        throw std::invalid_argument("sample at step " + std::to_string(s.step) + " has a vector of " +
                                    std::to_string(v->size()) + " entries in a chunk of " + std::to_string(m) +
                                    "-coordinate samples");
  return static_cast<int>(m);
}

void encodeSamples(const std::vector<sim::Sample>& samples, std::string& out) {
  encodeSamples(samples.data(), samples.size(), out);
}

void encodeSamples(const sim::Sample* samples, std::size_t n, std::string& out) {
  const int m = chunkCoordinates(samples, n);
  out.resize(n * bytesPerSample(m));
  char* p = out.data();
  for (const sim::Sample& s : std::span(samples, n)) {
    std::memcpy(p, &s.step, 8);
    p += 8;
    forEachField(s, m, [&](const double* values, std::size_t count) {
      std::memcpy(p, values, 8 * count);
      p += 8 * count;
    });
  }
}

void decodeSamples(const void* data, std::size_t bytes, int coordinates, std::vector<sim::Sample>& out) {
  const bool legacy = coordinates == kLegacyLayout;
  if (legacy) coordinates = kDof;
  if (!validCount(coordinates))
    throw std::runtime_error("archived sample chunk says its samples have " + std::to_string(coordinates) +
                             " coordinates (1 to " + std::to_string(kMaxCoordinates) + " are possible)");
  // A legacy blob is sized at 616 bytes a sample; its samples are packed 552 apart all the same.
  const std::size_t size = legacy ? kLegacyBytesPerSample : bytesPerSample(coordinates);
  if (bytes % size != 0)
    throw std::runtime_error("archived sample chunk of " + std::to_string(bytes) +
                             " bytes is not a whole number of " + std::to_string(size) + "-byte samples (" +
                             std::to_string(coordinates) + " coordinates" + (legacy ? ", schema 6" : "") + ")");
  const char* p = static_cast<const char*>(data);
  const std::size_t n = bytes / size;
  out.reserve(out.size() + n);
  for (std::size_t i = 0; i < n; ++i) {
    // Sized in place: VecN's storage is inline, so this allocates nothing.
    sim::Sample& s = out.emplace_back();
    for (auto* v : {&s.xi, &s.xi_dot, &s.xi_ref, &s.e, &s.u, &s.f_hat, &s.f, &s.s}) v->resize(coordinates);
    std::memcpy(&s.step, p, 8);
    p += 8;
    forEachField(s, coordinates, [&](double* values, std::size_t count) {
      std::memcpy(values, p, 8 * count);
      p += 8 * count;
    });
  }
}

}  // namespace amsim::archive
