// Names for the server's threads, as `top -H`, `ps -L`, perf and /proc/PID/task/*/comm show
// them: which thread uses the CPU is the first question when a server falls behind.
#pragma once

#include <pthread.h>

#include <string>

namespace amsim::sys {

// Names the calling thread (Linux keeps 15 characters; longer names are cut).
inline void nameCurrentThread(const std::string& name) {
  (void)::pthread_setname_np(::pthread_self(), name.substr(0, 15).c_str());
}

}  // namespace amsim::sys
