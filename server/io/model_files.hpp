// The scenario files of models/ compiled in, with the URDF each one names, so that their
// vehicles are presets (arm3-pyp, dual-arm) wherever presets are offered: `amsim run
// --scenario arm3-pyp`, GET /api/presets and the dashboard's session form.
#pragma once

#include <string>
#include <vector>

namespace amsim::io {

struct ModelFile {
  std::string file;  // its name in models/
  std::string scenario_json;
  std::string urdf_text;  // the file its model.urdf names
};

const std::vector<ModelFile>& shippedModelScenarios();

}  // namespace amsim::io
