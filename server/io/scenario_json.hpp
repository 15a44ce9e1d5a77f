// The scenario JSON format (docs/scenario.md, docs/scenario.schema.json) to and from
// sim::Scenario. A document may name a "preset" and override any field of it; objects
// merge field by field, arrays and values replace, and an object whose "type" differs
// from the one it overrides (a reference term, a controller) replaces it whole.
// Where an array is expected, an object whose keys are indices ("1") or, for the eight
// coordinates, coordinate names ("q2") patches single elements.
#pragma once

#include "sim/core/error.hpp"
#include "sim/scenario.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace amsim::io {

using Json = nlohmann::json;

// What a scenario document may make the reader do beyond parsing.
struct ScenarioReadOptions {
  // Read the file `model.urdf` names (a relative path from the working directory: a
  // scenario file's paths are made relative to its directory first, resolveScenarioPaths).
  // Off, `model.urdf` is an error pointing to `model.urdf_text`: the server reads no file a
  // client names.
  bool read_files = false;
};

// Parses and fully validates a scenario document. Throws an amsim::Error naming the path, the
// offending value and what was expected. `model.urdf` / `model.urdf_text` load the vehicle
// from a URDF (server/io/urdf_model; its errors get the field's path).
sim::Scenario scenarioFromJson(const Json& document, const ScenarioReadOptions& options = {});

// A scenario file's relative `model.urdf` made relative to the working directory: joined to
// `directory` (the file's; "" leaves it). Other fields and absolute paths are left alone.
void resolveScenarioPaths(Json& document, const std::string& directory);

// The complete, canonical form of a scenario (every field present); parsing it gives back
// the same scenario. A URDF vehicle's model is {"gravity", "urdf"} or {"gravity",
// "urdf_text"}, as it was given.
Json scenarioToJson(const sim::Scenario& scenario);

// Built-in presets: "paper", "paper-printed", "paper-l015", their converged-step forms
// "paper-converged" and "paper-l015-converged", and "paper-limited".
std::vector<std::string> presetNames();
bool isPreset(const std::string& name);
sim::Scenario presetScenario(const std::string& name);  // throws an Error for an unknown name
std::string presetDescription(const std::string& name);

// Controller gains as JSON: every gain; a per-coordinate gain is a number when all its
// values are equal and an array of one per coordinate otherwise.
Json gainsToJson(const control::ControllerGains& gains);
// Applies a partial gains object to `base` (same law) and validates the result with the
// law's own rules. `path` prefixes error paths (e.g. "controller.gains" or "gains").
control::ControllerGains gainsFromJson(const control::ControllerGains& base, const Json& patch, const std::string& path,
                                       const std::vector<std::string>& names = {});

// The disturbance as a JSON array of terms, and back (a whole replacement).
Json disturbanceToJson(const sim::Disturbance& disturbance);
sim::Disturbance disturbanceFromJson(const Json& terms, const std::string& path, int coordinates = kDof,
                                     const std::vector<std::string>& names = {});

// The JSON Schema (draft 2020-12) of a scenario document.
const Json& scenarioSchema();

// The `/api/controllers` catalogue is in controller_catalog.hpp, the `--set` path language
// in set_path.hpp.

}  // namespace amsim::io
