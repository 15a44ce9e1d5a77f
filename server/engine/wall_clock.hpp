// Wall-clock time as Unix seconds: the timestamps sessions and the archive record
// (created_at, state transitions), never used for pacing (that is the steady clock).
#pragma once

#include <chrono>

namespace amsim::engine {

inline double unixNow() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

}  // namespace amsim::engine
