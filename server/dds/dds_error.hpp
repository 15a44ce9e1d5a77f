// What the DDS layer throws when Fast DDS refuses to create an entity: an amsim::Error of
// kind kUnavailable (the API answers 503; `serve` reports it and exits), with the entity in
// the message. Fast DDS itself says why on its own log.
#pragma once

#include "sim/core/error.hpp"

#include <string>

namespace amsim::dds {

inline Error entityUnavailable(const std::string& what) {
  return Error(ErrorKind::kUnavailable, "dds_unavailable", "DDS: cannot create " + what);
}

}  // namespace amsim::dds
