#include "server/engine/study_service.hpp"

#include "server/engine/run_record.hpp"
#include "server/io/json_text.hpp"
#include "server/log/log.hpp"
#include "server/study/study_run_stepper.hpp"
#include "sim/core/error.hpp"

#include <algorithm>
#include <charconv>
#include <random>

namespace amsim::engine {

using nlohmann::json;

namespace {

constexpr auto kRateWindow = std::chrono::seconds(5);          // rate: runs over the last seconds
constexpr auto kEventInterval = std::chrono::milliseconds(250);  // at most 4 progress events/s

Error unknownStudy(const std::string& id) {
  return Error(ErrorKind::kNotFound, "not_found", "no study with id '" + id + "'", "id");
}

// A study's line in a listing, for a study held here or one only in the archive:
// {"id", "state", "created", "runs_done", "runs_total", "spec_hash", "controllers", "parameters"}.
json studyBrief(const std::string& id, const std::string& state, double created, std::uint64_t runs_done,
                const study::StudySpec& spec) {
  return {{"id", id},
          {"state", state},
          {"created", created},
          {"runs_done", runs_done},
          {"runs_total", spec.runCount()},
          {"spec_hash", spec.hash},
          {"controllers", spec.controllers},
          {"parameters", spec.parameterPaths()}};
}

}  // namespace

struct StudyService::Study {
  std::string id;
  study::StudySpec spec;
  std::string state = "running";
  std::string reason;
  double created = 0.0;
  double finished = 0.0;
  std::map<std::uint64_t, study::ParsedRow> rows;
  std::uint64_t failed = 0;     // invalid rows
  std::uint64_t next = 0;       // the next index that may lack a row
  std::uint64_t in_flight = 0;  // runs being computed
  std::atomic<bool> stop{false};  // cancelled or deleted: slots drop its runs
  std::deque<Clock::time_point> completions;  // within kRateWindow
  Clock::time_point started = Clock::now();
  Clock::time_point last_event{};
  bool running() const { return state == "running"; }
};

// A worker slot: one run at a time, advanced a slice per turn.
class StudyService::Slot final : public BackgroundTask {
 public:
  explicit Slot(StudyService& service) : service_(service) {}
  bool runSlice(Clock::duration budget) override {
    const auto deadline = Clock::now() + budget;
    try {
      do {
        if (!stepper_) {
          if (!service_.nextRun(study_, index_)) return false;
          stepper_ = std::make_unique<study::StudyRunStepper>(study_->spec, index_);
        }
        if (study_->stop.load()) {
          drop();
          continue;
        }
        if (stepper_->advanceUntil(deadline)) {
          std::string row = stepper_->row();
          stepper_.reset();
          service_.completeRun(study_, index_, std::move(row));
          study_.reset();
        }
      } while (Clock::now() < deadline);
    } catch (const std::exception& e) {
      // A run that throws (a bug, or memory) must not take the worker down.
      log::error("study_run_failed", {{"index", index_}, {"error", e.what()}});
      if (study_) drop();
    }
    return true;
  }

 private:
  void drop() {
    stepper_.reset();
    service_.releaseRun(study_);
    study_.reset();
  }
  StudyService& service_;
  std::shared_ptr<Study> study_;
  std::uint64_t index_ = 0;
  std::unique_ptr<study::StudyRunStepper> stepper_;
};

StudyService::StudyService(SimulationPool& pool, RunArchive* archive, const StudyLimits& limits,
                           SessionStarter start_session)
    : pool_(pool), archive_(archive), limits_(limits), start_session_(std::move(start_session)) {
  if (!archive_) return;
  std::vector<StudyRecord> records;
  try {
    records = archive_->studies();
  } catch (const std::exception& e) {
    log::error("studies_not_loaded", {{"error", e.what()}});
    return;
  }
  // In memory: every running study (it resumes) and the newest ended ones.
  std::size_t ended_kept = 0;
  std::lock_guard lock(mutex_);
  for (auto it = records.rbegin(); it != records.rend(); ++it) {
    const bool running = it->state == "running";
    if (!running && ended_kept >= limits_.max_studies) continue;
    auto s = loadArchived(it->id);
    if (!s) continue;
    if (!running) ++ended_kept;
    studies_[s->id] = s;
    order_.push_back(s->id);
  }
  std::sort(order_.begin(), order_.end(),
            [&](const std::string& a, const std::string& b) { return studies_.at(a)->created < studies_.at(b)->created; });
  std::size_t resumed = 0;
  for (auto& [id, s] : studies_)
    if (s->running()) {
      ++resumed;
      if (s->rows.size() == s->spec.runCount()) endLocked(*s, "finished", "");
    }
  if (resumed) log::info("studies_resumed", {{"count", resumed}});
  startSlotsLocked();
}

StudyService::~StudyService() { shutdown(); }

void StudyService::shutdown() {
  std::lock_guard lock(mutex_);
  stopping_ = true;
}

std::shared_ptr<StudyService::Study> StudyService::loadArchived(const std::string& id) const {
  if (!archive_) return nullptr;
  const auto record = archive_->study(id);
  if (!record) return nullptr;
  auto s = std::make_shared<Study>();
  s->id = record->id;
  s->state = record->state;
  s->reason = record->reason;
  s->created = record->created;
  s->finished = record->finished;
  try {
    s->spec = study::parseStudySpec(record->spec);
  } catch (const Error& e) {
    // A spec this version no longer accepts: listed, with no runs to compute.
    log::warn("study_spec_unreadable", {{"id", id}, {"error", e.what()}});
    return nullptr;
  }
  for (const auto& row : archive_->studyRows(id))
    if (auto parsed = study::parseRow(s->spec, row.text)) {
      if (parsed->status == "invalid") ++s->failed;
      s->rows.emplace(parsed->index, std::move(*parsed));
    }
  return s;
}

std::shared_ptr<StudyService::Study> StudyService::findLocked(const std::string& id) const {
  auto it = studies_.find(id);
  return it == studies_.end() ? nullptr : it->second;
}

std::shared_ptr<StudyService::Study> StudyService::require(const std::string& id) const {
  {
    std::lock_guard lock(mutex_);
    if (auto s = findLocked(id)) return s;
  }
  if (auto s = loadArchived(id)) return s;
  throw unknownStudy(id);
}

json StudyService::create(const json& document) {
  // Bases must be presets or inline scenarios: the server reads no files for a client.
  study::StudySpec spec = study::parseStudySpec(document);
  if (spec.runCount() > limits_.max_runs)
    throw Error(ErrorKind::kLimitReached, "limit_reached",
                "the study has " + std::to_string(spec.runCount()) + " runs, more than this server's --max-study-runs (" +
                    std::to_string(limits_.max_runs) + "); lower samples or the grid",
                "samples");
  auto s = std::make_shared<Study>();
  s->spec = std::move(spec);
  s->created = unixNow();
  std::vector<std::pair<std::shared_ptr<ClientChannel>, Frame>> out;
  json described;
  bool full = false;
  {
    std::lock_guard lock(mutex_);
    full = studies_.size() >= limits_.max_studies;
  }
  // A study evicted from memory is read back from the archive: let it have all the rows
  // first (outside the lock; eviction is rare).
  if (full && archive_) archive_->flush();
  {
    std::lock_guard lock(mutex_);
    if (stopping_) throw Error(ErrorKind::kConflict, "shutting_down", "the server is shutting down", "");
    evictLocked();
    static const std::string prefix = [] {
      std::random_device rd;
      const char* hex = "0123456789abcdef";
      std::string p = "st";
      for (int i = 0; i < 6; ++i) p += hex[rd() % 16];
      return p;
    }();
    do s->id = prefix + "-" + std::to_string(++counter_);
    while (studies_.count(s->id) || (archive_ && archive_->study(s->id)));
    studies_[s->id] = s;
    order_.push_back(s->id);
    saveLocked(*s);
    eventLocked(*s, out);
    startSlotsLocked();
    described = describeLocked(*s);
  }
  deliver(out);
  log::info("study_created", {{"id", s->id}, {"runs", s->spec.runCount()}, {"spec_hash", s->spec.hash}});
  return described;
}

void StudyService::evictLocked() {
  while (studies_.size() >= limits_.max_studies) {
    auto ended = std::find_if(order_.begin(), order_.end(), [&](const std::string& id) { return !studies_.at(id)->running(); });
    if (ended == order_.end())
      throw Error(ErrorKind::kLimitReached, "limit_reached",
                  "the server holds its maximum of " + std::to_string(limits_.max_studies) +
                      " studies and none has ended; cancel or delete one",
                  "");
    studies_.erase(*ended);  // stays in the archive
    order_.erase(ended);
  }
}

void StudyService::startSlotsLocked() {
  if (stopping_) return;
  bool work = false;
  for (const auto& [id, s] : studies_) work = work || (s->running() && s->next < s->spec.runCount());
  while (work && slots_ < pool_.workers()) {
    ++slots_;
    pool_.submit(std::make_shared<Slot>(*this));
  }
}

bool StudyService::nextRun(std::shared_ptr<Study>& study, std::uint64_t& index) {
  std::lock_guard lock(mutex_);
  if (!stopping_ && !order_.empty()) {
    for (std::size_t tried = 0; tried < order_.size(); ++tried) {
      const std::string& id = order_[cursor_++ % order_.size()];
      Study& s = *studies_.at(id);
      if (!s.running()) continue;
      while (s.next < s.spec.runCount() && s.rows.count(s.next)) ++s.next;  // resumed: rows kept
      if (s.next >= s.spec.runCount()) continue;
      index = s.next++;
      ++s.in_flight;
      study = studies_.at(id);
      return true;
    }
  }
  --slots_;
  return false;
}

void StudyService::releaseRun(const std::shared_ptr<Study>& study) {
  std::lock_guard lock(mutex_);
  --study->in_flight;
}

void StudyService::completeRun(const std::shared_ptr<Study>& study, std::uint64_t index, std::string row) {
  std::vector<std::pair<std::shared_ptr<ClientChannel>, Frame>> out;
  {
    std::lock_guard lock(mutex_);
    Study& s = *study;
    --s.in_flight;
    if (!s.running()) return;  // cancelled meanwhile: its finished rows only
    auto parsed = study::parseRow(s.spec, row);
    if (!parsed) return;  // cannot happen: the row was written for this spec
    if (parsed->status == "invalid") ++s.failed;
    s.rows.emplace(index, std::move(*parsed));
    ++runs_done_;
    const auto now = Clock::now();
    s.completions.push_back(now);
    while (!s.completions.empty() && now - s.completions.front() > kRateWindow) s.completions.pop_front();
    if (archive_ && studies_.count(s.id)) archive_->studyRowsAdded(s.id, {StudyRow{index, std::move(row)}});
    if (s.rows.size() == s.spec.runCount()) endLocked(s, "finished", "");
    if (now - s.last_event >= kEventInterval || !s.running()) eventLocked(s, out);
  }
  deliver(out);
}

void StudyService::endLocked(Study& s, const std::string& state, const std::string& reason) {
  s.state = state;
  s.reason = reason;
  s.finished = unixNow();
  if (state != "finished") s.stop = true;
  saveLocked(s);
  log::info("study_ended", {{"id", s.id}, {"state", state}, {"runs_done", s.rows.size()}});
}

void StudyService::saveLocked(const Study& s) {
  if (!archive_) return;
  archive_->studySaved({s.id, s.state, s.reason, s.created, s.finished, s.spec.hash, s.spec.canonical, 0});
}

json StudyService::briefLocked(const Study& s) const {
  return studyBrief(s.id, s.state, s.created, s.rows.size(), s.spec);
}

StudyService::Progress StudyService::progressLocked(const Study& s) const {
  // Rate: runs over the last kRateWindow (or since the study started, when younger).
  const auto now = Clock::now();
  const double window = std::min(std::chrono::duration<double>(kRateWindow).count(),
                                 std::chrono::duration<double>(now - s.started).count());
  std::size_t recent = 0;
  for (auto t : s.completions) recent += now - t <= kRateWindow;
  Progress p;
  p.rate = s.running() && window > 0.0 ? static_cast<double>(recent) / window : 0.0;
  const std::uint64_t left = s.spec.runCount() - s.rows.size();
  p.eta = !s.running() ? json(0.0) : p.rate > 0.0 ? json(static_cast<double>(left) / p.rate) : json(nullptr);
  return p;
}

json StudyService::describeLocked(const Study& s) const {
  json j = briefLocked(s);
  if (!s.reason.empty()) j["reason"] = s.reason;
  if (!s.running()) j["finished"] = s.finished;
  j["spec"] = s.spec.canonical;
  json grid = json::array();
  for (const auto& axis : s.spec.grid) grid.push_back({{"path", axis.path}, {"values", axis.values}});
  j["grid"] = grid;
  json random = json::array();
  for (const auto& [path, axis] : s.spec.canonical["random"].items()) {
    json entry = {{"path", path}};
    entry.update(axis);
    random.push_back(entry);
  }
  j["random"] = random;
  j["samples"] = s.spec.samples;
  j["runs_failed"] = s.failed;
  const Progress progress = progressLocked(s);
  j["rate"] = progress.rate;
  j["eta"] = progress.eta;
  std::vector<study::ParsedRow> rows;
  rows.reserve(s.rows.size());
  for (const auto& [index, row] : s.rows) rows.push_back(row);
  j["summary"] = study::summarize(s.spec, rows);
  return j;
}

json StudyService::list() const {
  json out = json::array();
  std::set<std::string> listed;
  {
    std::lock_guard lock(mutex_);
    for (auto it = order_.rbegin(); it != order_.rend(); ++it) {
      out.push_back(briefLocked(*studies_.at(*it)));
      listed.insert(*it);
    }
  }
  if (archive_) {
    std::vector<json> archived;
    for (const auto& r : archive_->studies()) {
      if (listed.count(r.id)) continue;
      try {
        archived.push_back(studyBrief(r.id, r.state, r.created, r.rows, study::parseStudySpec(r.spec)));
      } catch (const Error&) {
        // a spec this version cannot read is not listed
      }
    }
    for (auto& a : archived) out.push_back(std::move(a));
    std::stable_sort(out.begin(), out.end(),
                     [](const json& a, const json& b) { return a["created"].get<double>() > b["created"].get<double>(); });
  }
  return {{"studies", out}};
}

json StudyService::describe(const std::string& id) const {
  auto s = require(id);
  std::lock_guard lock(mutex_);
  return describeLocked(*s);
}

StudyResults StudyService::results(const std::string& id) const {
  auto s = require(id);
  StudyResults r;
  std::lock_guard lock(mutex_);
  r.spec_hash = s->spec.hash;
  const std::string header = study::resultsHeader(s->spec);
  r.csv = header;
  r.columns = study::splitCsv(header.substr(0, header.size() - 1));
  r.rows.reserve(s->rows.size());
  for (const auto& [index, row] : s->rows) {
    r.csv += row.text;
    r.csv += '\n';
    r.rows.push_back(study::splitCsv(row.text));
  }
  return r;
}

json StudyService::cancel(const std::string& id) {
  auto s = require(id);
  std::vector<std::pair<std::shared_ptr<ClientChannel>, Frame>> out;
  json described;
  {
    std::lock_guard lock(mutex_);
    if (!s->running())
      throw Error(ErrorKind::kConflict, "not_running", "study " + id + " has already ended (" + s->state + ")", "id");
    endLocked(*s, "cancelled", "cancelled by a client");
    eventLocked(*s, out);
    described = describeLocked(*s);
  }
  deliver(out);
  return described;
}

void StudyService::remove(const std::string& id) {
  std::vector<std::pair<std::shared_ptr<ClientChannel>, Frame>> out;
  {
    std::lock_guard lock(mutex_);
    auto s = findLocked(id);
    if (!s && !(archive_ && archive_->study(id))) throw unknownStudy(id);
    if (s) {
      s->stop = true;
      if (s->running()) s->state = "cancelled";
      studies_.erase(id);
      order_.erase(std::find(order_.begin(), order_.end(), id));
    }
    if (archive_) archive_->studyRemoved(id);
    deletedEventLocked(id, out);
  }
  deliver(out);
  log::info("study_deleted", {{"id", id}});
}

json StudyService::startRunSession(const std::string& id, const std::string& run, const json& body) {
  auto s = require(id);
  std::uint64_t index = 0;
  const auto r = std::from_chars(run.data(), run.data() + run.size(), index);
  if (run.empty() || r.ec != std::errc() || r.ptr != run.data() + run.size() || index >= s->spec.runCount())
    throw Error(ErrorKind::kInvalidInput, "out_of_range",
                "run must be a run index from 0 to " + std::to_string(s->spec.runCount() - 1) + ", got '" + run + "'",
                "run");
  if (!body.is_object()) throw Error(ErrorKind::kInvalidInput, "invalid_type", "the body must be a JSON object", "");
  json session = {{"scenario", study::runDocument(s->spec, study::runPoint(s->spec, index))}, {"mode", "realtime"}};
  for (const auto& [key, value] : body.items()) {
    if (key == "mode") session["mode"] = value;
    else if (key == "speed") session["rate"] = value;
    else
      throw Error(ErrorKind::kInvalidInput, "unknown_field", "unknown field '" + key + "' (expected mode, speed)", key);
  }
  return start_session_(session, {{"id", s->id}, {"run", index}});
}

// ---- progress events --------------------------------------------------------------------

void StudyService::eventLocked(Study& s, std::vector<std::pair<std::shared_ptr<ClientChannel>, Frame>>& out) {
  s.last_event = Clock::now();
  const Progress progress = progressLocked(s);
  const Frame frame = std::make_shared<const std::string>(io::toText(json{{"type", "study"},
                                                                           {"study", s.id},
                                                                           {"state", s.state},
                                                                           {"runs_done", s.rows.size()},
                                                                           {"runs_total", s.spec.runCount()},
                                                                           {"runs_failed", s.failed},
                                                                           {"rate", progress.rate},
                                                                           {"eta", progress.eta}}));
  for (auto it = subscribers_.begin(); it != subscribers_.end();) {
    auto channel = it->second.channel.lock();
    if (!channel || channel->closed()) {
      it = subscribers_.erase(it);
      continue;
    }
    if (it->second.all || it->second.studies.count(s.id)) out.emplace_back(channel, frame);
    ++it;
  }
}

void StudyService::deletedEventLocked(const std::string& id,
                                      std::vector<std::pair<std::shared_ptr<ClientChannel>, Frame>>& out) {
  const Frame frame =
      std::make_shared<const std::string>(io::toText(json{{"type", "study_deleted"}, {"study", id}}));
  for (auto& [channel_id, sub] : subscribers_) {
    auto channel = sub.channel.lock();
    if (channel && (sub.all || sub.studies.count(id))) out.emplace_back(channel, frame);
    sub.studies.erase(id);
  }
}

void StudyService::deliver(std::vector<std::pair<std::shared_ptr<ClientChannel>, Frame>>& out) {
  for (auto& [channel, frame] : out) channel->pushEvent(frame);
}

void StudyService::subscribe(const std::shared_ptr<ClientChannel>& channel, const std::string& study) {
  if (study != "*") require(study);  // 404 for an unknown study
  std::lock_guard lock(mutex_);
  Subscriber& sub = subscribers_[channel->id()];
  sub.channel = channel;
  if (study == "*") sub.all = true;
  else sub.studies.insert(study);
}

void StudyService::unsubscribe(std::uint64_t channel, const std::string& study) {
  std::lock_guard lock(mutex_);
  auto it = subscribers_.find(channel);
  if (it == subscribers_.end()) return;
  if (study == "*") it->second.all = false;
  else it->second.studies.erase(study);
  if (!it->second.all && it->second.studies.empty()) subscribers_.erase(it);
}

void StudyService::unsubscribeAll(std::uint64_t channel) {
  std::lock_guard lock(mutex_);
  subscribers_.erase(channel);
}

json StudyService::stats() const {
  std::lock_guard lock(mutex_);
  std::size_t running = 0;
  for (const auto& [id, s] : studies_) running += s->running();
  return {{"running", running}, {"in_memory", studies_.size()}, {"runs_done", runs_done_}};
}

}  // namespace amsim::engine
