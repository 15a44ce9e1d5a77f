// A hand-checked reading of the well-formed JSON control command
// {"op": "control", "seq": k, "u": [8 numbers]} (members in any order, JSON whitespace
// anywhere between tokens), so that the command every control instant brings costs no JSON
// tree and no allocation. It only ever accepts: anything else (another member, an escape in
// a string, null in u, 7 numbers, malformed text, ...) gives nullopt and goes to the full
// parse, which answers with exactly the error it always has. What it accepts, the full parse
// reads as the same seq and the same doubles (numbers convert as nlohmann::json converts
// them: integers through uint64/int64, the rest correctly rounded); the fuzz target checks
// both agree (tests/fuzz).
#pragma once

#include "sim/core/types.hpp"

#include <cstdint>
#include <optional>
#include <string_view>

namespace amsim::net {

struct ScannedControlCommand {
  std::uint64_t seq = 0;
  double u[kDof] = {};
};

std::optional<ScannedControlCommand> scanControlCommand(std::string_view text) noexcept;

}  // namespace amsim::net
