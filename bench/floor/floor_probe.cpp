// The machine's own real-time floor (issue 21): a bare periodic thread that sleeps to
// absolute deadlines with clock_nanosleep and records how late each wake-up is. Run beside
// every real-time benchmark, at that benchmark's rate, so each figure is read against what
// the machine itself allows while it carries the same load. A measurement, not a test.
//
// Usage: floor_probe [--rate-hz 1000] [--seconds 10] [--fifo]
// Prints one JSON line: ticks, late (woke later than one period after its deadline),
// late_fraction, lateness p50/p99/p999/max in seconds (exact, from every tick), and the
// scheduling policy actually obtained. --fifo asks for SCHED_FIFO priority 1 and says so
// in the output when the system refuses it (the probe then runs SCHED_OTHER).
#include <pthread.h>
#include <sched.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

struct Options {
  double rate_hz = 1000.0;
  double seconds = 10.0;
  bool fifo = false;
};

[[noreturn]] void usage(const char* problem) {
  std::fprintf(stderr, "floor_probe: %s\nusage: floor_probe [--rate-hz HZ] [--seconds S] [--fifo]\n", problem);
  std::exit(2);
}

double positiveNumber(const char* flag, const char* text) {
  if (text == nullptr) usage((std::string(flag) + " needs a value").c_str());
  char* end = nullptr;
  const double value = std::strtod(text, &end);
  if (end == text || *end != '\0' || !(value > 0.0) || !std::isfinite(value)) {
    usage((std::string(flag) + ": expected a positive number, got '" + text + "'").c_str());
  }
  return value;
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--rate-hz") o.rate_hz = positiveNumber("--rate-hz", argv[++i]);
    else if (flag == "--seconds") o.seconds = positiveNumber("--seconds", argv[++i]);
    else if (flag == "--fifo") o.fifo = true;
    else usage(("unknown option " + flag).c_str());
  }
  return o;
}

constexpr long kNanosPerSecond = 1'000'000'000L;

void advance(timespec& t, long nanos) {
  t.tv_nsec += nanos;
  while (t.tv_nsec >= kNanosPerSecond) {
    t.tv_nsec -= kNanosPerSecond;
    ++t.tv_sec;
  }
}

double secondsBetween(const timespec& from, const timespec& to) {
  return static_cast<double>(to.tv_sec - from.tv_sec) + 1e-9 * static_cast<double>(to.tv_nsec - from.tv_nsec);
}

double quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(sorted.size())));
  return sorted[std::clamp<std::size_t>(rank, 1, sorted.size()) - 1];
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  std::string policy = "other";
  std::string refused;
  if (o.fifo) {
    sched_param param{};
    param.sched_priority = 1;
    const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
    if (rc == 0) policy = "fifo";
    else refused = std::strerror(rc);
  }
  const long period_ns = std::lround(1e9 / o.rate_hz);
  const auto ticks = static_cast<std::size_t>(std::llround(o.seconds * o.rate_hz));
  std::vector<double> lateness;
  lateness.reserve(ticks);

  timespec deadline{};
  clock_gettime(CLOCK_MONOTONIC, &deadline);
  for (std::size_t i = 0; i < ticks; ++i) {
    advance(deadline, period_ns);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &deadline, nullptr) == EINTR) {
    }
    timespec woke{};
    clock_gettime(CLOCK_MONOTONIC, &woke);
    lateness.push_back(std::max(0.0, secondsBetween(deadline, woke)));
  }

  const double period = 1e-9 * static_cast<double>(period_ns);
  const auto late = static_cast<std::size_t>(std::count_if(lateness.begin(), lateness.end(), [&](double l) { return l > period; }));
  std::sort(lateness.begin(), lateness.end());
  std::printf(
      "{\"probe\":\"floor\",\"rate_hz\":%g,\"seconds\":%g,\"policy\":\"%s\",%s\"ticks\":%zu,\"late\":%zu,"
      "\"late_fraction\":%.6g,\"p50\":%.6g,\"p99\":%.6g,\"p999\":%.6g,\"max\":%.6g}\n",
      o.rate_hz, o.seconds, policy.c_str(), refused.empty() ? "" : ("\"fifo_refused\":\"" + refused + "\",").c_str(),
      lateness.size(), late, lateness.empty() ? 0.0 : static_cast<double>(late) / static_cast<double>(lateness.size()),
      quantile(lateness, 0.5), quantile(lateness, 0.99), quantile(lateness, 0.999), lateness.empty() ? 0.0 : lateness.back());
  return 0;
}
