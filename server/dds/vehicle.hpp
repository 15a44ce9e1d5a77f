// What a session's generalized coordinates are called and measured in: the payload of the
// amsim/v2/vehicle topic (idl/amsim_v2.idl), which tells a reader what element i of every
// v2 sequence means.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace amsim::dds {

// The most coordinates a v2 type carries: 6 + 14 arm joints (sim::kMaxCoordinates; the IDL
// bounds, sequence<double, 20>, must agree).
inline constexpr std::size_t kV2MaxCoordinates = 20;
// The bounds of a name and a unit in the IDL (string<64>, string<8>).
inline constexpr std::size_t kV2MaxNameLength = 64;
inline constexpr std::size_t kV2MaxUnitLength = 8;

struct VehicleDescription {
  std::vector<std::string> names;  // x, y, z, phi, theta, psi, then the URDF joint names
  std::vector<std::string> units;  // "m" (x, y, z, prismatic joints) or "rad"
  bool empty() const { return names.empty() && units.empty(); }
};

// Checks a description against the v2 types: as many units as names, 1..20 of them, names
// non-empty, unique and at most 64 characters, units "m" or "rad". Throws amsim::Error
// (invalid_field / out_of_range) naming the field, e.g. "vehicle.units[7]".
void validateVehicle(const VehicleDescription& vehicle);

// The names a session opened without any (the DDS test publisher; sessions of the server
// always pass theirs to DdsBridge::openSession) gets from its sample size: x, y, z, phi,
// theta, psi, q1..qn, with units m for x, y, z and rad for the rest. Throws out_of_range
// (path "coordinates") outside 6..20.
VehicleDescription guessVehicleFromSampleSize(std::size_t coordinates);

}  // namespace amsim::dds
