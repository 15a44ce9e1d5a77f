#include "server/archive/control_codec.hpp"

#include <bit>
#include <cstring>
#include <stdexcept>

namespace amsim::archive {

static_assert(std::endian::native == std::endian::little,
              "the archive stores little-endian values; add byte swapping for this platform");

void encodeControls(const std::vector<engine::AppliedControl>& controls, std::string& out) {
  out.resize(controls.size() * kBytesPerControl);
  char* p = out.data();
  for (const auto& c : controls) {
    std::memcpy(p, &c.step, 8);
    std::memcpy(p + 8, &c.seq, 8);
    std::memcpy(p + 16, c.u.data(), 8 * 8);
    p += kBytesPerControl;
  }
}

void decodeControls(const void* data, std::size_t bytes, std::vector<engine::AppliedControl>& out) {
  if (bytes % kBytesPerControl != 0)
    throw std::runtime_error("archived control chunk of " + std::to_string(bytes) +
                             " bytes is not a whole number of " + std::to_string(kBytesPerControl) +
                             "-byte entries");
  const char* p = static_cast<const char*>(data);
  const std::size_t n = bytes / kBytesPerControl;
  out.reserve(out.size() + n);
  for (std::size_t i = 0; i < n; ++i, p += kBytesPerControl) {
    engine::AppliedControl c;
    std::memcpy(&c.step, p, 8);
    std::memcpy(&c.seq, p + 8, 8);
    std::memcpy(c.u.data(), p + 16, 8 * 8);
    out.push_back(c);
  }
}

}  // namespace amsim::archive
