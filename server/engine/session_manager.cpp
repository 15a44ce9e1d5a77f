#include "server/engine/session_manager.hpp"

#include "amsim/version.hpp"
#include "server/io/json_text.hpp"
#include "server/log/log.hpp"
#include "server/sys/heap_trim.hpp"
#include "server/sys/thread_name.hpp"
#include "sim/core/error.hpp"

#include <algorithm>
#include <iterator>
#include <random>
#include <set>

namespace amsim::engine {

using nlohmann::json;

SessionManager::SessionManager(const EngineConfig& config, ExternalPublisher* publisher,
                               RunArchive* archive)
    : config_(config),
      publisher_(publisher),
      archive_(archive),
      pool_(config.pool),
      started_(std::chrono::steady_clock::now()),
      rate_at_(started_) {
  studies_ = std::make_unique<StudyService>(pool_, archive_, config_.studies, [this](const json& body, const json& study) {
    return create(body, study)->describe();
  });
  housekeeping_ = std::thread([this] {
    sys::nameCurrentThread("amsim-housekeep");
    housekeepingLoop();
  });
}

SessionManager::~SessionManager() { shutdown(); }

namespace {
// How often ended sessions are looked at until they are settled: the delay between the bus
// writing a session's last sample and the archive getting its final description.
constexpr std::chrono::milliseconds kHousekeepingInterval{20};
// How often, at most, the heap's free pages are given back (sys::returnFreeHeapToSystem)
// while sessions end: often enough that what ended sessions freed does not stay resident
// between them (a churn of short sessions otherwise grows RSS by a few MiB of scattered
// free pages), rarely enough that the walk over the arenas (1 to 15 ms, on this thread)
// stays a fraction of a percent of a core. An idle server does not trim.
constexpr std::chrono::seconds kHeapTrimInterval{2};
}  // namespace

void SessionManager::housekeepingLoop() {
  std::vector<std::shared_ptr<Session>> unsettled;
  auto trimmed_at = std::chrono::steady_clock::now();
  std::uint64_t dropped_at_trim = 0;
  bool freed_since_trim = false;
  std::unique_lock lock(housekeeping_mutex_);
  while (!housekeeping_cv_.wait_for(lock, kHousekeepingInterval, [&] { return housekeeping_stop_; })) {
    lock.unlock();
    std::uint64_t dropped = 0;
    {
      std::lock_guard sessions_lock(mutex_);
      for (const auto& [id, s] : sessions_)
        if (!s->settled() && isTerminal(s->state())) unsettled.push_back(s);
      dropped = sessions_dropped_;
    }
    for (const auto& s : unsettled) s->settle();
    // Settling frees an ended session's sample history once the archive holds it.
    freed_since_trim = freed_since_trim || !unsettled.empty() || dropped != dropped_at_trim;
    unsettled.clear();  // the last reference may go here, outside mutex_
    if (const auto now = std::chrono::steady_clock::now(); freed_since_trim && now - trimmed_at >= kHeapTrimInterval) {
      sys::returnFreeHeapToSystem();
      trimmed_at = now;
      dropped_at_trim = dropped;
      freed_since_trim = false;
    }
    lock.lock();
  }
}

LatenessHistogram SessionManager::controlRoundTrip() const {
  std::vector<std::shared_ptr<Session>> all;
  {
    std::lock_guard lock(mutex_);
    for (const auto& [id, s] : sessions_) all.push_back(s);
  }
  LatenessHistogram merged;
  for (const auto& s : all) merged.merge(s->controlRoundTrip());
  return merged;
}

LatenessHistogram SessionManager::lateness() const {
  std::vector<std::shared_ptr<Session>> all;
  {
    std::lock_guard lock(mutex_);
    for (const auto& [id, s] : sessions_) all.push_back(s);
  }
  LatenessHistogram merged;
  for (const auto& s : all)
    if (s->mode() == RunMode::kRealtime) merged.merge(s->lateness());
  return merged;
}

std::string SessionManager::newId() {
  // Random prefix so ids from an earlier server run never name a session of this one.
  static const std::string prefix = [] {
    std::random_device rd;
    const char* hex = "0123456789abcdef";
    std::string p;
    for (int i = 0; i < 6; ++i) p += hex[rd() % 16];
    return p;
  }();
  return prefix + "-" + std::to_string(++counter_);
}

std::shared_ptr<Session> SessionManager::create(const json& body, const json& study) {
  SessionSpec spec = parseSessionSpec(body, config_.defaults);
  spec.options.study = study;
  std::shared_ptr<Session> session;
  bool full = false;
  {
    std::lock_guard lock(mutex_);
    full = sessions_.size() >= config_.max_sessions;
  }
  // A session evicted from memory stays readable from the archive: let the archive have
  // all of it first (outside the lock; eviction is rare).
  if (full && archive_) archive_->flush();
  {
    std::lock_guard lock(mutex_);
    if (sessions_.size() >= config_.max_sessions) {
      auto ended = std::find_if(order_.begin(), order_.end(), [&](const std::string& id) {
        return isTerminal(sessions_.at(id)->state());
      });
      if (ended == order_.end())
        throw Error(ErrorKind::kLimitReached, "too_many_sessions",
                       "the server holds its maximum of " + std::to_string(config_.max_sessions) +
                           " sessions and none has ended; stop or delete one",
                       "");
      sessions_.erase(*ended);
      order_.erase(ended);
      ++sessions_dropped_;
    }
    std::string id = newId();
    // Ids carry a random per-process prefix; skip any an earlier process archived.
    while (archive_ && archive_->contains(id)) id = newId();
    session = std::make_shared<Session>(id, std::move(spec), config_.limits, publisher_, archive_, &pool_);
    sessions_.emplace(id, session);
    order_.push_back(id);
  }
  log::info("session_created", {{"id", session->id()}, {"mode", modeName(session->mode())}});
  pool_.schedule(session);
  return session;
}

void SessionManager::busControlCommand(const std::string& id, std::uint64_t seq, const double* u,
                                       std::size_t n) noexcept {
  try {
    if (auto session = findLive(id)) session->acceptControl(seq, u, n);  // no reply path: no JSON
  } catch (const Error&) {
    // Rejected (counted and reported on the session) or the session has ended.
  } catch (const std::exception& e) {
    log::warn("bus_control_command_failed", {{"id", id}, {"seq", seq}, {"error", e.what()}});
  }
}

void SessionManager::busControllersChanged(bool matched, bool joined) noexcept {
  try {
    for (const auto& session : live()) session->busControllersChanged(matched, joined);
  } catch (const std::exception& e) {
    log::warn("bus_controllers_changed_failed", {{"error", e.what()}});
  }
}

namespace {

Error unknownSession(const std::string& id) {
  return Error(ErrorKind::kNotFound, "unknown_session", "no session with id '" + id + "'", "id");
}

}  // namespace

std::shared_ptr<Session> SessionManager::get(const std::string& id) const {
  if (auto session = findLive(id)) return session;
  if (archive_) {
    if (auto run = archive_->describe(id))
      throw Error(ErrorKind::kConflict, "session_archived",
                     "session " + id + " is archived (" + run->value("state", "ended") +
                         "); it can be read, exported, replayed or deleted, not controlled",
                     "id");
  }
  throw unknownSession(id);
}

std::shared_ptr<Session> SessionManager::findLive(const std::string& id) const {
  std::lock_guard lock(mutex_);
  auto it = sessions_.find(id);
  return it == sessions_.end() ? nullptr : it->second;
}

json SessionManager::describe(const std::string& id) const {
  if (auto session = findLive(id)) return session->describe();
  if (archive_)
    if (auto run = archive_->describe(id)) return *run;
  throw unknownSession(id);
}

json SessionManager::commandLog(const std::string& id) const {
  if (auto session = findLive(id)) return session->commandLog();
  if (archive_)
    if (auto commands = archive_->commands(id)) {
      json log = {{"session", id}, {"commands", *commands}};
      // An external law's run: its applied u (a built-in law's run has none).
      if (auto controls = archive_->controls(id); controls && !controls->empty())
        log["controls"] = appliedControlsToJson(*controls);
      return log;
    }
  throw unknownSession(id);
}

io::SampleSet SessionManager::samples(const std::string& id, const SampleQuery& query) const {
  // Named after the run's vehicle here, wherever the samples come from, so that a URDF
  // vehicle's CSV has its joints' columns.
  if (auto session = findLive(id)) {
    // An ended run that the archive holds whole ("complete": its last record is committed)
    // is answered from the archive, so its samples read the same before and after a
    // restart (and beyond the memory ring); source=archive reads what is written so far.
    const bool archived_whole = archive_ && archive_->status(id).value("state", "") == "complete";
    std::optional<io::SampleSet> set;
    if (archive_ && (query.full_archive || (isTerminal(session->state()) && archived_whole)))
      set = archive_->samples(id, query);
    if (!set) set = session->samples(query);
    io::nameColumns(*set, session->scenario());
    return *std::move(set);
  }
  if (archive_)
    if (auto set = archive_->samples(id, query)) {
      if (auto run = archive_->describe(id); run && run->contains("scenario")) io::nameColumns(*set, (*run)["scenario"]);
      return *std::move(set);
    }
  throw unknownSession(id);
}

json SessionManager::exportRun(const std::string& id) const {
  json run = describe(id);
  json commands = commandLog(id)["commands"];
  SampleQuery all;
  all.full_archive = archive_ != nullptr;
  return io::runExportDocument(std::move(run), std::move(commands), io::sampleSetToJson(id, this->samples(id, all)));
}

std::shared_ptr<Session> SessionManager::replay(const std::string& id, const json& overrides) {
  if (!overrides.is_object())
    throw Error(ErrorKind::kInvalidInput, "invalid_type", "the request body must be a JSON object (or empty)", "");
  json body;
  if (auto session = findLive(id)) body = session->replayBody();
  if (body.is_null()) {
    std::optional<json> run = archive_ ? archive_->describe(id) : std::nullopt;
    if (!run) throw unknownSession(id);
    auto commands = archive_->commands(id);
    body = {{"scenario", (*run)["scenario"]}, {"replay", commands ? *commands : json::array()}};
    // An external law's run replays its applied u with no controller attached.
    const json& controller = (*run)["scenario"].value("controller", json::object());
    if (controller.is_object() && controller.value("type", "") == "external")
      if (auto controls = archive_->controls(id)) body["controls"] = appliedControlsToJson(*controls);
    for (const char* key : {"mode", "rate", "stream_hz", "dds_hz", "history_hz", "archive_hz"})
      if (run->contains(key)) body[key] = (*run)[key];
  }
  static const std::set<std::string> allowed = {"mode", "rate", "stream_hz", "dds_hz", "history_hz", "archive_hz"};
  for (const auto& [key, value] : overrides.items()) {
    if (!allowed.count(key))
      throw Error(ErrorKind::kInvalidInput, "unknown_field",
                     "unknown field '" + key + "' (a replay may set mode, rate, stream_hz, dds_hz, history_hz, archive_hz)", key);
    body[key] = value;
  }
  body["replay_of"] = id;
  return create(body);
}

std::vector<std::shared_ptr<Session>> SessionManager::live() const {
  std::lock_guard lock(mutex_);
  std::vector<std::shared_ptr<Session>> all;
  all.reserve(order_.size());
  for (const auto& id : order_) all.push_back(sessions_.at(id));
  return all;
}

void SessionManager::remove(const std::string& id) {
  std::shared_ptr<Session> session;
  {
    std::lock_guard lock(mutex_);
    auto it = sessions_.find(id);
    if (it != sessions_.end()) {
      session = it->second;
      sessions_.erase(it);
      order_.erase(std::remove(order_.begin(), order_.end(), id), order_.end());
      ++sessions_dropped_;
    }
  }
  if (session) {
    try {
      if (!isTerminal(session->state())) session->stop();
    } catch (const Error&) {
      // it ended on its own in the meantime
    }
  }
  const bool archived = archive_ && archive_->remove(id);
  if (!session && !archived) throw unknownSession(id);
}

json SessionManager::list() const { return list(SessionListQuery{}); }

json SessionManager::list(const SessionListQuery& query) const {
  const bool newest = query.newest_first;
  const auto before = [newest](const json& a, const json& b) {
    return listedBefore(listPosition(a), listPosition(b), newest);
  };
  // The live half, in memory: at most max_sessions briefs.
  std::set<std::string> live_ids;
  std::vector<json> live_page;
  std::uint64_t total = 0;
  for (const auto& s : live()) {
    json brief = s->brief();
    live_ids.insert(s->id());
    if (query.filter.archived == true || !passesFilter(brief, query.filter)) continue;
    ++total;
    if (!query.after || listedBefore(*query.after, listPosition(brief), newest)) live_page.push_back(std::move(brief));
  }
  std::sort(live_page.begin(), live_page.end(), before);

  // Enough of each half to fill the page after the offset, and one more to know whether a
  // next page exists.
  std::optional<std::size_t> wanted;
  if (query.limit) wanted = query.offset + *query.limit + 1;
  if (wanted && live_page.size() > *wanted) live_page.resize(*wanted);
  // Archived runs ranked below offset - (live sessions after the cursor) fall inside the
  // offset whatever the merge does: the archive skips them in SQL instead of handing them over.
  std::size_t offset = query.offset;
  std::vector<json> archived_page;
  if (archive_ && query.filter.archived != false) {
    SessionListQuery archive_query = query;
    archive_query.offset = offset > live_page.size() ? offset - live_page.size() : 0;
    archive_query.limit = wanted;
    if (wanted) archive_query.limit = *wanted - archive_query.offset;
    ArchivedBriefs archived = archive_->listBriefs(archive_query, live_ids);
    total += archived.total;
    archived_page = std::move(archived.briefs);
    offset -= archive_query.offset;
  }

  std::vector<json> merged;
  merged.reserve(live_page.size() + archived_page.size());
  std::merge(std::make_move_iterator(live_page.begin()), std::make_move_iterator(live_page.end()),
             std::make_move_iterator(archived_page.begin()), std::make_move_iterator(archived_page.end()),
             std::back_inserter(merged), before);
  json sessions = json::array();
  const std::size_t end = query.limit ? std::min(merged.size(), offset + *query.limit) : merged.size();
  for (std::size_t i = offset; i < end; ++i) sessions.push_back(std::move(merged[i]));
  json next = nullptr;
  if (query.limit && merged.size() > end && !sessions.empty()) next = encodeCursor(listPosition(sessions.back()));
  return {{"sessions", std::move(sessions)}, {"total", total}, {"next_cursor", std::move(next)}};
}

json SessionManager::health() const {
  std::size_t n = 0;
  {
    std::lock_guard lock(mutex_);
    n = sessions_.size();
  }
  const double uptime = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  return {{"status", "ok"}, {"version", std::string(kVersion)}, {"uptime", uptime}, {"sessions", n}};
}

json SessionManager::stats() const {
  std::vector<std::shared_ptr<Session>> all;
  json dds = nullptr;
  {
    std::lock_guard lock(mutex_);
    for (const auto& [id, s] : sessions_) all.push_back(s);
  }
  if (publisher_) dds = publisher_->totals();
  json by_state = {{"running", 0}, {"paused", 0},   {"finished", 0},
                   {"stopped", 0}, {"diverged", 0}, {"failed", 0}};
  LatenessHistogram lateness;
  std::size_t subscribers = 0;
  json link = {{"sessions", 0}, {"connected", 0}, {"waiting", 0}};
  for (const char* key : {"requests", "commands", "late", "ignored", "rejected", "timeouts"}) link[key] = 0;
  for (const auto& s : all) {
    if (s->externalControl()) {
      const json l = s->controllerLink();
      if (l.value("transport", "") == "replay") continue;
      link["sessions"] = link["sessions"].get<std::uint64_t>() + 1;
      link["connected"] = link["connected"].get<std::uint64_t>() + (l.value("connected", false) ? 1 : 0);
      link["waiting"] = link["waiting"].get<std::uint64_t>() + (l.value("waiting", false) ? 1 : 0);
      for (const char* key : {"requests", "commands", "late", "ignored", "rejected", "timeouts"})
        link[key] = link[key].get<std::uint64_t>() + l.value(key, std::uint64_t{0});
    }
    by_state[stateName(s->state())] = by_state[stateName(s->state())].get<int>() + 1;
    if (s->mode() == RunMode::kRealtime) lateness.merge(s->lateness());
    subscribers += s->subscriberCount();
  }
  double steps_per_second = 0.0;
  {
    // Rate over the interval since the previous measurement (at least 0.5 s apart).
    std::lock_guard lock(rate_mutex_);
    const auto now = std::chrono::steady_clock::now();
    const double elapsed = std::chrono::duration<double>(now - rate_at_).count();
    const std::uint64_t steps = pool_.stepsTotal();
    if (elapsed >= 0.5) {
      steps_per_second_ = static_cast<double>(steps - rate_steps_) / elapsed;
      rate_steps_ = steps;
      rate_at_ = now;
    }
    steps_per_second = steps_per_second_;
  }
  return {{"sessions", {{"total", all.size()}, {"by_state", by_state}}},
          {"workers", pool_.workers()},
          {"scheduling", {{"policy", pool_.settings().fifo_priority > 0 ? "fifo" : "normal"},
                          {"priority", pool_.settings().fifo_priority},
                          {"spin_us", pool_.settings().spin.count()},
                          {"wake_hold_us", pool_.settings().wake_hold.count()}}},
          {"steps_total", pool_.stepsTotal()},
          {"steps_per_second", steps_per_second},
          {"lateness", {{"batches", lateness.count()},
                        {"p50", lateness.quantile(0.5)},
                        {"p90", lateness.quantile(0.9)},
                        {"p99", lateness.quantile(0.99)},
                        {"max", lateness.max()},
                        {"resolution", LatenessHistogram::resolution()}}},
          {"clients", telemetry_.clients.load()},
          {"subscriptions", subscribers},
          {"frames_sent", telemetry_.frames_sent.load()},
          {"frames_dropped", telemetry_.frames_dropped.load()},
          {"events_sent", telemetry_.events_sent.load()},
          {"controller_link", link},
          {"dds", dds},
          {"archive", archive_ ? archive_->stats() : json(nullptr)},
          {"studies", studies_->stats()}};
}

void SessionManager::shutdown() {
  {
    std::lock_guard lock(housekeeping_mutex_);
    housekeeping_stop_ = true;
  }
  housekeeping_cv_.notify_all();
  if (housekeeping_.joinable()) housekeeping_.join();
  studies_->shutdown();
  pool_.stop();
  std::vector<std::shared_ptr<Session>> all;
  {
    std::lock_guard lock(mutex_);
    for (const auto& [id, s] : sessions_) all.push_back(s);
  }
  for (const auto& s : all) {
    if (!isTerminal(s->state())) {
      try {
        s->stop();
      } catch (const Error&) {
        // ended in the meantime
      }
    }
  }
}

}  // namespace amsim::engine
