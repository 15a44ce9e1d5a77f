#include "server/dds/vehicle.hpp"

#include "sim/core/error.hpp"

#include <set>
#include <utility>

namespace amsim::dds {

namespace {
std::string at(const char* field, std::size_t i) {
  return std::string("vehicle.") + field + "[" + std::to_string(i) + "]";
}
}  // namespace

void validateVehicle(const VehicleDescription& vehicle) {
  const std::size_t n = vehicle.names.size();
  if (n == 0 || n > kV2MaxCoordinates) {
    throw rangeError("vehicle.names", "DDS: a vehicle has 1.." + std::to_string(kV2MaxCoordinates) +
                                          " coordinate names, got " + std::to_string(n));
  }
  if (vehicle.units.size() != n) {
    throw rangeError("vehicle.units", "DDS: a vehicle needs one unit per coordinate name (" + std::to_string(n) +
                                          "), got " + std::to_string(vehicle.units.size()));
  }
  std::set<std::string> seen;
  for (std::size_t i = 0; i < n; ++i) {
    const std::string& name = vehicle.names[i];
    if (name.empty() || name.size() > kV2MaxNameLength) {
      throw rangeError(at("names", i), "DDS: a coordinate name has 1.." + std::to_string(kV2MaxNameLength) +
                                           " characters, got " + std::to_string(name.size()));
    }
    // Readers look coordinates up by name: two of the same name would be ambiguous.
    if (!seen.insert(name).second) throw fieldError(at("names", i), "DDS: coordinate name '" + name + "' repeats");
    const std::string& unit = vehicle.units[i];
    if (unit != "m" && unit != "rad") {
      throw fieldError(at("units", i), "DDS: the unit of '" + name + "' must be \"m\" or \"rad\", got \"" + unit + "\"");
    }
  }
}

VehicleDescription guessVehicleFromSampleSize(std::size_t coordinates) {
  if (coordinates < 6 || coordinates > kV2MaxCoordinates) {
    throw rangeError("coordinates", "DDS: a vehicle has 6.." + std::to_string(kV2MaxCoordinates) +
                                        " coordinates, got " + std::to_string(coordinates));
  }
  VehicleDescription v;
  v.names = {"x", "y", "z", "phi", "theta", "psi"};
  v.units = {"m", "m", "m", "rad", "rad", "rad"};
  for (std::size_t j = 1; j + 6 <= coordinates; ++j) {
    // Appended rather than "q" + to_string(j), which trips g++ 12's false -Wrestrict.
    std::string name = "q";
    name += std::to_string(j);
    v.names.push_back(std::move(name));
    v.units.push_back("rad");
  }
  return v;
}

}  // namespace amsim::dds
