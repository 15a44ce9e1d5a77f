// The `/api/controllers` catalogue: every law with its gain table (name, symbol,
// description, rule, per_coordinate, default), and the external law's settings with their
// values and defaults, for documentation and the dashboard's forms. Read from the laws'
// gain tables and sim/external_control.hpp, never written out by hand.
#pragma once

#include <nlohmann/json.hpp>

namespace amsim::io {

// [{"type", "label", "description", "observer_default", "gains": [...], "external"?}, ...]
nlohmann::json controllersJson();

}  // namespace amsim::io
