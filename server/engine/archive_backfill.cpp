#include "server/engine/archive_backfill.hpp"

#include "server/io/result_json.hpp"
#include "server/log/log.hpp"
#include "server/sys/thread_name.hpp"
#include "server/sys/thread_priority.hpp"
#include "sim/metrics.hpp"
#include "sim/simulation.hpp"

#include <algorithm>
#include <cstring>
#include <limits>
#include <optional>
#include <set>
#include <vector>

namespace amsim::engine {

using nlohmann::json;

namespace {

bool sameBits(const double* a, const double* b, std::size_t n) { return std::memcmp(a, b, n * sizeof(double)) == 0; }

// Whether two samples are the same bits in every field the archive stores.
bool sameSample(const sim::Sample& a, const sim::Sample& b) {
  if (a.step != b.step || !sameBits(&a.t, &b.t, 1)) return false;
  const VecN* va[] = {&a.xi, &a.xi_dot, &a.xi_ref, &a.e, &a.u, &a.f_hat, &a.f, &a.s};
  const VecN* vb[] = {&b.xi, &b.xi_dot, &b.xi_ref, &b.e, &b.u, &b.f_hat, &b.f, &b.s};
  for (std::size_t i = 0; i < std::size(va); ++i)
    if (va[i]->size() != vb[i]->size() ||
        !sameBits(va[i]->data(), vb[i]->data(), static_cast<std::size_t>(va[i]->size())))
      return false;
  return sameBits(a.c_hat.data(), b.c_hat.data(), 3);
}

// Consecutive open gaps (no stored sample between them), checked at their outer edges.
struct Span {
  std::uint64_t first = 0, last = 0;
  std::vector<SampleGap> gaps;
};

// Runs the run as a Session would (session.cpp: stepOnce, serveControl, completeStep) and
// hands every archived sample (step % every == 0) to `emit` until it returns false or the
// run ends. Returns the last sample reached.
template <class Emit>
sim::Sample resimulate(const SessionSpec& spec, std::uint64_t every, std::uint64_t until_step,
                       const std::atomic<bool>& cancelled, sim::MetricsAccumulator& metrics, Emit&& emit) {
  const sim::Scenario& scenario = *spec.scenario;
  const RunOptions& o = spec.options;
  sim::Simulation sim(scenario);
  const std::uint64_t total = scenario.totalSteps();
  std::size_t change_next = 0, control_next = 0;
  VecN held = VecN::Zero(sim.coordinates());  // the vehicle's 6 + n
  // An external law's u at this step from the applied-control log, else the last one held.
  auto applyLogged = [&] {
    const std::uint64_t seq = sim.steps();
    const auto& log = *o.replay_controls;
    while (control_next < log.size() && log[control_next].step < seq) ++control_next;
    if (control_next < log.size() && log[control_next].step == seq) held = log[control_next++].u;
    return sim.applyControl(held);
  };
  auto recorded = [&]() {
    metrics.add(sim.sample());  // every step, as Session::record
    return sim.steps() % every != 0 || emit(sim.sample());
  };
  if (sim.awaitingControl()) {
    if (!o.replay_controls) throw std::runtime_error("the run has an external controller but no applied-control log");
    if (!applyLogged()) return sim.sample();
  }
  if (!recorded()) return sim.sample();
  for (;;) {
    if (total > 0 && sim.steps() >= total) break;
    if (o.stop_step > 0 && sim.steps() >= o.stop_step) break;
    if (sim.steps() >= until_step) break;  // where the run ended
    if ((sim.steps() & 4095) == 0 && cancelled.load()) throw std::runtime_error("cancelled: the server is stopping");
    const std::uint64_t next = sim.steps() + 1;
    while (change_next < o.replay.size() && o.replay[change_next].step <= next) {
      const ScheduledChange& change = o.replay[change_next++];
      if (change.step != next) continue;
      if (change.gains) sim.queueGains(*change.gains);
      if (change.disturbance) sim.queueDisturbance(*change.disturbance);
    }
    if (!sim.advance()) break;  // diverged: the run recorded no sample for this step
    if (sim.awaitingControl()) {
      if (!o.replay_controls) throw std::runtime_error("the run has an external controller but no applied-control log");
      if (!applyLogged()) break;
    }
    if (!recorded()) break;
  }
  return sim.sample();
}

// The run's stored metrics are the re-simulation's, to the bit (JSON keeps doubles exact):
// keyed by the vehicle's coordinate names, or positionally (q1, q2, ... beyond the base)
// as a description that does not name the vehicle's joints keys them.
bool sameMetrics(const sim::MetricsSummary& summary, const std::vector<std::string>& names, const json& stored) {
  if (json::parse(io::metricsToJson(summary, names).dump()) == stored) return true;
  return json::parse(io::metricsToJson(summary).dump()) == stored;
}

void refuseAll(RunArchive& archive, const std::string& id, const std::vector<SampleGap>& gaps,
               const std::string& reason, BackfillResult& result) {
  for (const auto& g : gaps) {
    archive.refuseGap(id, g, reason);
    ++result.gaps_refused;
  }
  log::error("archive_backfill_refused", {{"id", id}, {"gaps", gaps.size()}, {"reason", reason}});
}

}  // namespace

BackfillResult backfillRun(RunArchive& archive, const std::string& id, const ServerDefaults& defaults,
                           const std::atomic<bool>& cancelled) {
  BackfillResult result;
  std::vector<SampleGap> open;
  for (auto& g : archive.gaps(id))
    if (g.error.empty()) open.push_back(std::move(g));
  if (open.empty()) return result;
  const std::optional<json> run = archive.describe(id);
  if (!run) return result;  // deleted meanwhile
  try {
    const std::uint64_t every = std::max<std::uint64_t>(1, (*run)["archive"].value("every_steps", std::uint64_t{1}));
    // The body a replay of the run is created from (SessionManager::replay), with the
    // changes it replayed itself when it is a replay: a replay's own command log holds only
    // its own commands, so those of the runs it replays (replay_of, up the chain) are added.
    json body = {{"scenario", (*run)["scenario"]}, {"mode", "fast"}};
    json changes = json::array();
    std::string source = id;
    std::set<std::string> seen{id};
    for (;;) {
      const auto commands = archive.commands(source);
      if (!commands)
        throw std::runtime_error("it replays run " + source + ", which is no longer archived (its changes are unknown)");
      for (const auto& c : *commands) changes.push_back(c);
      const std::optional<json> of_run = source == id ? run : archive.describe(source);
      const std::string of = of_run ? of_run->value("replay_of", "") : "";
      if (of.empty() || !seen.insert(of).second) break;
      source = of;
    }
    std::stable_sort(changes.begin(), changes.end(), [](const json& a, const json& b) {
      return a.value("step", std::uint64_t{0}) < b.value("step", std::uint64_t{0});
    });
    body["replay"] = std::move(changes);
    const json& controller = (*run)["scenario"].value("controller", json::object());
    if (controller.is_object() && controller.value("type", "") == "external")
      if (auto controls = archive.controls(id)) body["controls"] = appliedControlsToJson(*controls);
    const SessionSpec spec = parseSessionSpec(body, defaults);

    std::sort(open.begin(), open.end(), [](const SampleGap& a, const SampleGap& b) { return a.first_step < b.first_step; });
    std::vector<Span> spans;
    for (const auto& g : open) {
      if (!spans.empty() && g.first_step == spans.back().last + every) {
        spans.back().last = g.last_step;
        spans.back().gaps.push_back(g);
      } else {
        spans.push_back({g.first_step, g.last_step, {g}});
      }
    }
    // The stored neighbours of each span.
    struct Edges {
      std::optional<sim::Sample> left, right;
    };
    std::vector<Edges> edges(spans.size());
    for (std::size_t i = 0; i < spans.size(); ++i) {
      const Span& s = spans[i];
      const std::uint64_t left = s.first >= every ? s.first - every : s.first;
      for (const auto& stored : archive.storedSamples(id, left, s.last + every)) {
        if (s.first >= every && stored.step == s.first - every) edges[i].left = stored;
        if (stored.step == s.last + every) edges[i].right = stored;
        if (stored.step >= s.first && stored.step <= s.last) {
          refuseAll(archive, id, s.gaps, "step " + std::to_string(stored.step) + " of the gap is stored already", result);
          return result;
        }
      }
    }
    const std::uint64_t want_until = spans.back().last + every;
    // Re-simulate up to the last span's right neighbour; keep what the spans need.
    std::vector<std::vector<sim::Sample>> missing(spans.size());
    std::vector<std::optional<sim::Sample>> at_left(spans.size()), at_right(spans.size());
    std::size_t span = 0;
    sim::MetricsAccumulator metrics(spec.scenario->metrics, spec.scenario->actuators.limits);
    const auto run_steps = run->value("steps", std::uint64_t{0});
    const sim::Sample last = resimulate(spec, every, run_steps > 0 ? run_steps : std::numeric_limits<std::uint64_t>::max(), cancelled, metrics,
                                        [&](const sim::Sample& s) {
      while (span < spans.size() && s.step > spans[span].last + every) ++span;
      if (span < spans.size()) {
        const Span& sp = spans[span];
        if (sp.first >= every && s.step == sp.first - every) at_left[span] = s;
        if (s.step >= sp.first && s.step <= sp.last) missing[span].push_back(s);
        if (s.step == sp.last + every) at_right[span] = s;
      }
      return s.step < want_until;
    });

    const std::string final_state = run->value("state", "");
    const bool ended = final_state == "finished" || final_state == "stopped" || final_state == "diverged" ||
                       final_state == "failed";
    for (std::size_t i = 0; i < spans.size(); ++i) {
      const Span& s = spans[i];
      std::string problem;
      if (edges[i].left && (!at_left[i] || !sameSample(*at_left[i], *edges[i].left)))
        problem = "the re-simulated sample at step " + std::to_string(s.first - every) +
                  " differs from the stored one (the run does not replay bit for bit)";
      else if (edges[i].right && (!at_right[i] || !sameSample(*at_right[i], *edges[i].right)))
        problem = "the re-simulated sample at step " + std::to_string(s.last + every) +
                  " differs from the stored one (the run does not replay bit for bit)";
      else if (!edges[i].right) {
        // The gap ends the run: the re-simulation must end where the run did.
        const double t = run->value("t", -1.0);
        const auto steps = run->value("steps", std::uint64_t{0});
        if (!ended)
          problem = "the run was " + final_state + " with the gap at its end: no stored sample after it to check against";
        else if (last.step != steps || !sameBits(&last.t, &t, 1))
          problem = "the re-simulation ends at step " + std::to_string(last.step) + ", the run ended at step " +
                    std::to_string(steps);
        // Its metrics (over every step) must be the run's, to the bit (JSON keeps doubles exact).
        else if (!run->contains("metrics") || (*run)["metrics"].is_null())
          problem = "the run has no final metrics to check a gap at its end against";
        else if (!sameMetrics(metrics.summary(), sim::coordinateNames(*spec.scenario), (*run)["metrics"]))
          problem = "the re-simulated run's metrics differ from the run's (it does not replay bit for bit)";
      }
      std::size_t expected = 0;
      for (const auto& g : s.gaps) expected += g.samples;
      if (problem.empty() && missing[i].size() != expected)
        problem = "the re-simulation gives " + std::to_string(missing[i].size()) + " samples for " +
                  std::to_string(expected) + " missing";
      if (!problem.empty()) {
        refuseAll(archive, id, s.gaps, problem, result);
        continue;
      }
      std::size_t at = 0;
      for (const auto& g : s.gaps) {
        std::vector<sim::Sample> part(missing[i].begin() + static_cast<std::ptrdiff_t>(at),
                                      missing[i].begin() + static_cast<std::ptrdiff_t>(at + g.samples));
        at += g.samples;
        result.samples_filled += part.size();
        ++result.gaps_filled;
        archive.fillGap(id, g, std::move(part));
      }
    }
  } catch (const std::exception& e) {
    if (cancelled.load()) return result;  // left open for the next start
    refuseAll(archive, id, open, std::string("cannot re-simulate the run: ") + e.what(), result);
    return result;
  }
  archive.flush();
  if (result.gaps_filled > 0)
    log::info("archive_backfilled", {{"id", id}, {"gaps", result.gaps_filled}, {"samples", result.samples_filled}});
  return result;
}

ArchiveBackfill::ArchiveBackfill(RunArchive& archive, ServerDefaults defaults)
    : archive_(archive), defaults_(defaults) {
  thread_ = std::thread([this] {
    sys::nameCurrentThread("amsim-backfill");
    sys::lowerCurrentThreadPriority();  // behind the simulation workers, like the writer
    loop();
  });
}

ArchiveBackfill::~ArchiveBackfill() {
  stopping_ = true;
  wake_.notify_all();
  thread_.join();
}

void ArchiveBackfill::loop() {
  while (!stopping_.load()) {
    {
      std::unique_lock lock(mutex_);
      wake_.wait_for(lock, kPollInterval, [&] { return stopping_.load(); });
    }
    if (stopping_.load()) break;
    std::vector<std::string> ids;
    try {
      ids = archive_.runsToBackfill();
    } catch (const std::exception& e) {
      log::warn("archive_backfill_list_failed", {{"error", e.what()}});
      continue;
    }
    const std::set<std::string> listed(ids.begin(), ids.end());
    std::erase_if(attempted_, [&](const auto& entry) { return !listed.count(entry.first); });
    for (const auto& id : ids) {
      if (stopping_.load()) break;
      const auto now = std::chrono::steady_clock::now();
      auto it = attempted_.find(id);
      if (it != attempted_.end() && now - it->second < kRetryAfter) continue;
      attempted_[id] = now;
      backfillRun(archive_, id, defaults_, stopping_);
    }
  }
}

}  // namespace amsim::engine
