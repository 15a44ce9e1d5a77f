// A hand-checked reading of the well-formed JSON control command
// {"op": "control", "seq": k, "u": [N numbers]} (members in any order, JSON whitespace
// anywhere between tokens; 1 <= N <= kMaxCoordinates), so that the command every control
// instant brings costs no JSON tree and no allocation. Whether N is the session's count is
// the session's to check (as for the full parse). It only ever accepts: anything else
// (another member, an escape in a string, null in u, an empty or too long u, malformed
// text, ...) gives nullopt and goes to the full parse, which answers with exactly the error
// it always has. What it accepts, the full parse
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
  int count = 0;  // u's length
  double u[kMaxCoordinates] = {};
};

std::optional<ScannedControlCommand> scanControlCommand(std::string_view text) noexcept;

}  // namespace amsim::net
