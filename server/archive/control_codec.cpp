#include "server/archive/control_codec.hpp"

#include "sim/core/types.hpp"

#include <bit>
#include <cstring>
#include <stdexcept>

namespace amsim::archive {

static_assert(std::endian::native == std::endian::little,
              "the archive stores little-endian values; add byte swapping for this platform");

void encodeControls(const std::vector<engine::AppliedControl>& controls, std::string& out) {
  const std::size_t coordinates = controls.empty() ? 0 : static_cast<std::size_t>(controls.front().u.size());
  const std::size_t entry = bytesPerControl(coordinates);
  out.resize(controls.size() * entry);
  char* p = out.data();
  for (const auto& c : controls) {
    if (static_cast<std::size_t>(c.u.size()) != coordinates)
      throw std::invalid_argument("an applied-control chunk mixes u of " + std::to_string(coordinates) + " and " +
                                  std::to_string(c.u.size()) + " values");
    std::memcpy(p, &c.step, 8);
    std::memcpy(p + 8, &c.seq, 8);
    std::memcpy(p + 16, c.u.data(), 8 * coordinates);
    p += entry;
  }
}

void decodeControls(const void* data, std::size_t bytes, std::size_t entries, std::vector<engine::AppliedControl>& out) {
  if (entries == 0 || bytes % entries != 0 || bytes / entries < 16 || (bytes / entries - 16) % 8 != 0)
    throw std::runtime_error("archived control chunk of " + std::to_string(bytes) + " bytes is not " +
                             std::to_string(entries) + " entries of one vehicle's size");
  const std::size_t entry = bytes / entries;
  const std::size_t coordinates = (entry - 16) / 8;
  if (coordinates < static_cast<std::size_t>(kBaseCoordinates) || coordinates > static_cast<std::size_t>(kMaxCoordinates))
    throw std::runtime_error("archived control chunk has entries of " + std::to_string(coordinates) +
                             " coordinates (6 to " + std::to_string(kMaxCoordinates) + " are possible)");
  const char* p = static_cast<const char*>(data);
  out.reserve(out.size() + entries);
  for (std::size_t i = 0; i < entries; ++i, p += entry) {
    engine::AppliedControl c;
    std::memcpy(&c.step, p, 8);
    std::memcpy(&c.seq, p + 8, 8);
    c.u.resize(static_cast<Eigen::Index>(coordinates));
    std::memcpy(c.u.data(), p + 16, 8 * coordinates);
    out.push_back(c);
  }
}

}  // namespace amsim::archive
