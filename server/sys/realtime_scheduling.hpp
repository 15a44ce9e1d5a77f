// Opt-in real-time scheduling (`amsim serve --realtime-priority N`): SCHED_FIFO for the
// threads whose work is due at fixed instants, the simulation workers and the network
// I/O threads. Under the default policy a thread that sleeps until a deadline wakes when
// the kernel gets to it, 50-80 us later on this kind of machine and milliseconds later now
// and then when the cores are busy; a SCHED_FIFO thread preempts every normal thread at
// once. The price: while it runs, normal threads (the API's handlers, the archive and DDS
// writers) wait, so only work that is due is run at that priority (simulation_pool.cpp
// drops it for fast sessions and study slices), and the kernel's real-time throttling
// (sched_rt_runtime_us) keeps a share of each second for everything else.
#pragma once

#include <string>

namespace amsim::sys {

inline constexpr int kMinFifoPriority = 1;
inline constexpr int kMaxFifoPriority = 99;

// Makes the calling thread SCHED_FIFO at `priority`; "" when done, else why not (a
// sentence naming the cause and what allows it).
std::string enterFifoScheduling(int priority);
// Makes the calling thread use the normal policy again (SCHED_OTHER, nice unchanged).
void leaveFifoScheduling();
// Whether this process may use SCHED_FIFO at `priority`, tried on a short-lived thread so
// that the caller's own policy stays as it is: "" when it may, else why not.
std::string fifoSchedulingRefusal(int priority);

}  // namespace amsim::sys
