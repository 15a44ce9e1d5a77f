#include "server/archive/sample_codec.hpp"

#include <bit>
#include <span>
#include <cstring>
#include <stdexcept>

namespace amsim::archive {

static_assert(std::endian::native == std::endian::little,
              "the archive stores little-endian values; add byte swapping for this platform");

namespace {

// The doubles of a sample in storage order (S is Sample or const Sample).
template <class S, class Visit>
void forEachField(S& s, Visit&& visit) {
  visit(&s.t, 1);
  for (auto* v : {&s.xi, &s.xi_dot, &s.xi_ref, &s.e, &s.u, &s.f_hat, &s.f, &s.s}) visit(v->data(), 8);
  visit(s.c_hat.data(), 3);
}

}  // namespace

void encodeSamples(const std::vector<sim::Sample>& samples, std::string& out) {
  encodeSamples(samples.data(), samples.size(), out);
}

void encodeSamples(const sim::Sample* samples, std::size_t n, std::string& out) {
  out.resize(n * kBytesPerSample);
  char* p = out.data();
  for (const sim::Sample& s : std::span(samples, n)) {
    std::memcpy(p, &s.step, 8);
    p += 8;
    forEachField(s, [&](const double* values, std::size_t n) {
      std::memcpy(p, values, 8 * n);
      p += 8 * n;
    });
  }
}

void decodeSamples(const void* data, std::size_t bytes, std::vector<sim::Sample>& out) {
  if (bytes % kBytesPerSample != 0)
    throw std::runtime_error("archived sample chunk of " + std::to_string(bytes) +
                             " bytes is not a whole number of " + std::to_string(kBytesPerSample) +
                             "-byte samples");
  const char* p = static_cast<const char*>(data);
  const std::size_t n = bytes / kBytesPerSample;
  out.reserve(out.size() + n);
  for (std::size_t i = 0; i < n; ++i) {
    sim::Sample s;
    std::memcpy(&s.step, p, 8);
    p += 8;
    forEachField(s, [&](double* values, std::size_t count) {
      std::memcpy(values, p, 8 * count);
      p += 8 * count;
    });
    out.push_back(s);
  }
}

}  // namespace amsim::archive
