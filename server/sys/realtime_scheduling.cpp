#include "server/sys/realtime_scheduling.hpp"

#include <pthread.h>
#include <sched.h>

#include <cerrno>
#include <cstring>
#include <thread>

namespace amsim::sys {

namespace {

std::string refusal(int priority, int error) {
  const std::string what = "the system refuses SCHED_FIFO at priority " + std::to_string(priority) + " (" +
                           std::strerror(error) + ")";
  if (error == EPERM)
    return what +
           ": run as root or with CAP_SYS_NICE (a container: --cap-add SYS_NICE), or allow it with "
           "RLIMIT_RTPRIO (`ulimit -r " +
           std::to_string(priority) +
           "`, or rtprio in /etc/security/limits.conf); under cgroup v2 with real-time group "
           "scheduling the cgroup needs a cpu.rt_runtime_us budget";
  if (error == EINVAL)
    return what + ": the priority must be " + std::to_string(kMinFifoPriority) + "-" + std::to_string(kMaxFifoPriority);
  return what;
}

}  // namespace

std::string enterFifoScheduling(int priority) {
  if (priority < kMinFifoPriority || priority > kMaxFifoPriority) return refusal(priority, EINVAL);
  sched_param param{};
  param.sched_priority = priority;
  const int error = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  return error == 0 ? std::string() : refusal(priority, error);
}

void leaveFifoScheduling() {
  sched_param param{};
  param.sched_priority = 0;
  (void)pthread_setschedparam(pthread_self(), SCHED_OTHER, &param);  // always allowed
}

std::string fifoSchedulingRefusal(int priority) {
  std::string why;
  std::thread probe([&] { why = enterFifoScheduling(priority); });
  probe.join();
  return why;
}

}  // namespace amsim::sys
