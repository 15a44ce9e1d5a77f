// The one rule for a telemetry rate, wherever it is asked for (a session's stream_hz, the
// hz of a subscription over /api/ws, the ?hz= of a stream socket): a finite number in
// (0, 100 kHz]. A subscriber gets at most one frame per step however high it asks; the cap
// only bounds what one request can make a session do.
#pragma once

#include "server/io/json_text.hpp"
#include "sim/core/error.hpp"

#include <cmath>
#include <string>

namespace amsim::engine {

inline constexpr double kMaxStreamHz = 100000.0;

inline bool isStreamHz(double hz) { return std::isfinite(hz) && hz > 0.0 && hz <= kMaxStreamHz; }

// Returns hz, or throws rangeError at `path`.
inline double requireStreamHz(double hz, const std::string& path) {
  if (!isStreamHz(hz))
    throw rangeError(path, path + " must be a number in (0, 100000], got " + io::toText(hz));
  return hz;
}

}  // namespace amsim::engine
