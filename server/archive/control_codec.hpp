// The archive's storage format for a chunk of an external-controller run's applied-control
// log: per entry the step and the seq answered (uint64 each) and u (one double per
// coordinate of the vehicle: 8 for the paper's), little-endian IEEE-754, packed without
// padding. Raw doubles, so a replay from the archive applies exactly the u that was
// applied. A chunk's row keeps its entry count, so the entry size, and with it the
// coordinate count, follows from the blob's (chunks written before vehicles of other sizes
// have 8). Changing this layout needs a schema migration (schema.cpp).
#pragma once

#include "server/engine/applied_control.hpp"

#include <cstddef>
#include <string>
#include <vector>

namespace amsim::archive {

// The bytes of one entry for a vehicle of `coordinates` coordinates.
inline constexpr std::size_t bytesPerControl(std::size_t coordinates) { return 8 + 8 + 8 * coordinates; }

// Throws std::invalid_argument when the entries' u do not all have the same size.
void encodeControls(const std::vector<engine::AppliedControl>& controls, std::string& out);
// Throws std::runtime_error when the blob is not `entries` entries of one vehicle's size.
void decodeControls(const void* data, std::size_t bytes, std::size_t entries, std::vector<engine::AppliedControl>& out);

}  // namespace amsim::archive
