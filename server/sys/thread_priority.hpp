// Scheduling priority for the server's throughput threads (the archive writer, the DDS
// writer). They only drain bounded queues, so when the cores are busy they should give
// way to the simulation workers, whose batches are due at fixed instants: a worker that
// wakes on time but waits behind a writer's time slice is a late batch. A lower priority
// (a higher nice value) makes the kernel run a waking worker first; the writers still get
// whatever CPU is left, and a queue that overflows drops (and counts) its own samples.
#pragma once

#include <sys/resource.h>
#include <unistd.h>

namespace amsim::sys {

// Nice value of a thread that drains a queue for the disk or the network.
inline constexpr int kBackgroundNice = 10;

// Lowers the calling thread's priority (Linux: per-thread nice). Best effort: a failure
// leaves the thread at the normal priority, which is only slower to give way.
inline void lowerCurrentThreadPriority(int nice_value = kBackgroundNice) {
  (void)::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), nice_value);
}

}  // namespace amsim::sys
