// The archive's storage format for a chunk of an external-controller run's applied-control
// log: per entry the step and the seq answered (uint64 each) and u (8 doubles),
// little-endian IEEE-754, packed without padding. Raw doubles, so a replay from the
// archive applies exactly the u that was applied. Changing this layout needs a schema
// migration (schema.cpp).
#pragma once

#include "server/engine/applied_control.hpp"

#include <cstddef>
#include <string>
#include <vector>

namespace amsim::archive {

inline constexpr std::size_t kBytesPerControl = 8 + 8 + 8 * 8;

void encodeControls(const std::vector<engine::AppliedControl>& controls, std::string& out);
// Throws std::runtime_error when the blob's size is not a whole number of entries.
void decodeControls(const void* data, std::size_t bytes, std::vector<engine::AppliedControl>& out);

}  // namespace amsim::archive
