#include "server/archive/sqlite_archive.hpp"

#include "server/archive/data_dir_lock.hpp"
#include "server/archive/sample_codec.hpp"
#include "server/archive/schema.hpp"
#include "server/io/json_text.hpp"
#include "server/engine/run_record.hpp"
#include "server/log/log.hpp"

#include <SQLiteCpp/Database.h>
#include <SQLiteCpp/Statement.h>
#include <SQLiteCpp/Transaction.h>
#include <SQLiteCpp/VariadicBind.h>

#include <algorithm>

namespace amsim::archive {

using engine::unixNow;
using nlohmann::json;

namespace {

// Why a run shown to a reader without a server is interrupted although its row says live.
constexpr const char* kNoServerReason =
    "the server stopped while the run was live (no server holds the data dir now)";

bool isLiveState(const std::string& state) { return state == "running" || state == "paused"; }

json briefOf(const json& describe) {
  json brief = json::object();
  for (const char* key : engine::kBriefFields)
    if (describe.contains(key)) brief[key] = describe[key];
  return brief;
}

// What a run's row says of where it is; newer than its stored description until the run
// has ended (the final description is written last).
struct RunPosition {
  std::string state, reason;
  double t = 0.0;
  std::int64_t steps = 0;
  bool ended = false;  // the final description is stored
};

// Overlays the row's position on a stored description (or brief) when that is older than
// the row, or the run was interrupted. Returns whether the run counts as interrupted.
bool overlayPosition(json& run, const RunPosition& row, bool server_running) {
  const bool interrupted = row.state == "interrupted" || (isLiveState(row.state) && !server_running);
  if (!interrupted && row.ended) return false;
  run["state"] = interrupted ? "interrupted" : row.state;
  const std::string& reason = interrupted && row.reason.empty() ? std::string(kNoServerReason) : row.reason;
  if (!reason.empty()) run["reason"] = reason;
  run["t"] = row.t;
  run["steps"] = row.steps;
  return interrupted;
}

// Sessions of an earlier process lose their live-only fields when they become archived.
void markArchived(json& run) {
  run["archived"] = true;
  run["subscribers"] = 0;
}

}  // namespace

std::filesystem::path SqliteArchive::databasePath(const std::filesystem::path& dir) { return dir / "runs.db"; }

SqliteArchive::SqliteArchive(const ArchiveOptions& options) : options_(options) {
  namespace fs = std::filesystem;
  const std::string dir = options_.dir.string();
  if (options_.mode == OpenMode::kReadOnly) {
    if (!fs::exists(databasePath(options_.dir)))
      throw ArchiveError("no archive in " + dir + " (expected " + databasePath(options_.dir).string() +
                         "; is --data-dir right?)");
  } else {
    std::error_code ec;
    fs::create_directories(options_.dir, ec);
    if (ec) throw ArchiveError("cannot create the data dir " + dir + ": " + ec.message());
    if (!fs::is_directory(options_.dir)) throw ArchiveError("the data dir " + dir + " is not a directory");
  }

  if (options_.mode == OpenMode::kServer) {
    lock_ = std::make_unique<DataDirLock>(DataDirLock::acquire(options_.dir));
    server_running_ = true;
  } else {
    server_running_ = DataDirLock::heldByServer(options_.dir);
  }

  try {
    openDatabase();
  } catch (const SQLite::Exception& e) {
    throw ArchiveError("cannot open the archive " + databasePath(options_.dir).string() + ": " + e.what());
  } catch (const std::runtime_error& e) {
    throw ArchiveError("cannot open the archive " + databasePath(options_.dir).string() + ": " + e.what());
  }
  if (options_.mode == OpenMode::kServer) writer_ = std::thread([this] { writerLoop(); });
}

SqliteArchive::~SqliteArchive() {
  if (writer_.joinable()) {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    wake_writer_.notify_all();
    writer_.join();
  }
  writer_db_.reset();
  {
    std::lock_guard lock(reader_mutex_);
    reader_db_.reset();
  }
}

void SqliteArchive::openDatabase() {
  const std::string path = databasePath(options_.dir).string();
  if (options_.mode == OpenMode::kReadOnly) {
    reader_db_ = std::make_unique<SQLite::Database>(path, SQLite::OPEN_READONLY);
    reader_db_->setBusyTimeout(5000);
    const int version = schemaVersion(*reader_db_);
    if (version != kSchemaVersion)
      throw std::runtime_error("its schema version is " + std::to_string(version) + ", this amsim reads " +
                               std::to_string(kSchemaVersion) + " (open it once with `amsim serve` to migrate)");
    return;
  }
  auto db = std::make_unique<SQLite::Database>(path, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
  db->setBusyTimeout(5000);
  db->exec("PRAGMA foreign_keys = ON");
  configureNewDatabase(*db);
  // WAL: readers (HTTP threads, the CLI) never block the writer; NORMAL sync keeps every
  // committed batch across a process crash (kill -9) and loses at most the last batches
  // on power loss, never the database.
  const std::string journal = db->execAndGet("PRAGMA journal_mode = WAL").getString();
  if (journal != "wal") throw std::runtime_error("cannot switch to WAL journaling (got '" + journal + "')");
  db->exec("PRAGMA synchronous = NORMAL");
  migrate(*db);
  if (options_.mode == OpenMode::kServer) {
    writer_db_ = std::move(db);
    markInterrupted();
    SQLite::Statement ids(*writer_db_, "SELECT id FROM runs");
    while (ids.executeStep()) known_.insert(ids.getColumn(0).getString());
  } else {
    writer_db_ = std::move(db);  // kMaintain: used synchronously by remove()
  }
  reader_db_ = std::make_unique<SQLite::Database>(path, SQLite::OPEN_READONLY);
  reader_db_->setBusyTimeout(5000);
}

void SqliteArchive::markInterrupted() {
  // Runs still running or paused belong to a process that died (this one holds the lock):
  // they end at their last stored sample.
  SQLite::Transaction tx(*writer_db_);
  SQLite::Statement live(*writer_db_, "SELECT id, t, steps FROM runs WHERE state IN ('running', 'paused')");
  SQLite::Statement update(*writer_db_,
                           "UPDATE runs SET state = 'interrupted', reason = ?, ended_at = ? WHERE id = ?");
  SQLite::Statement transition(*writer_db_,
                               "INSERT INTO transitions (run_id, at, state, reason, t, steps) VALUES (?, ?, 'interrupted', ?, ?, ?)");
  const double now = unixNow();
  while (live.executeStep()) {
    const std::string id = live.getColumn(0).getString();
    const double t = live.getColumn(1).getDouble();
    const std::int64_t steps = live.getColumn(2).getInt64();
    const std::string reason = "the server stopped while the run was live; archived up to t = " +
                               std::to_string(t) + " s (step " + std::to_string(steps) + ")";
    SQLite::bind(update, reason, now, id);
    update.exec();
    update.reset();
    SQLite::bind(transition, id, now, reason, t, steps);
    transition.exec();
    transition.reset();
    ++interrupted_at_open_;
  }
  tx.commit();
}

// ---- recording ------------------------------------------------------------------------

void SqliteArchive::enqueue(Record record) {
  {
    std::lock_guard lock(mutex_);
    queued_samples_ += record.samples.size();
    queue_.push_back(std::move(record));
    ++enqueued_;
  }
  wake_writer_.notify_one();
}

void SqliteArchive::runStarted(const std::string& id, const json& describe) {
  {
    std::lock_guard lock(mutex_);
    live_[id] = RunStatus{};
  }
  enqueue({Kind::kStart, id, describe, {}});
}

void SqliteArchive::commandChanged(const std::string& id, const json& command) {
  enqueue({Kind::kCommand, id, command, {}});
}

void SqliteArchive::stateChanged(const std::string& id, const engine::StateTransition& transition) {
  // Stored as the JSON a transition list shows.
  enqueue({Kind::kState, id,
           {{"state", transition.state},
            {"reason", transition.reason},
            {"t", transition.t},
            {"steps", transition.steps},
            {"at", transition.at}},
           {}});
}

bool SqliteArchive::appendSamples(const std::string& id, std::vector<sim::Sample>&& chunk) {
  const std::size_t n = chunk.size();
  {
    std::lock_guard lock(mutex_);
    auto& run = live_[id];
    // A bounded queue: the simulation never waits for the disk, and a disk that cannot
    // keep up costs this run these samples (counted, shown in its archive status).
    if (!run.error.empty() || queued_samples_ + n > options_.max_queue_samples) {
      run.dropped += n;
      samples_dropped_ += n;
      return false;
    }
    queued_samples_ += n;
    queue_.push_back({Kind::kSamples, id, nullptr, std::move(chunk)});
    ++enqueued_;
  }
  wake_writer_.notify_one();
  return true;
}

void SqliteArchive::runEnded(const std::string& id, const json& describe) {
  enqueue({Kind::kEnd, id, describe, {}});
}

void SqliteArchive::flush() {
  std::unique_lock lock(mutex_);
  const std::uint64_t target = enqueued_;
  flush_requested_ = std::max(flush_requested_, target);
  wake_writer_.notify_one();
  written_.wait(lock, [&] { return done_ >= target || !writer_.joinable(); });
}

void SqliteArchive::writerLoop() {
  std::deque<Record> batch;
  for (;;) {
    {
      std::unique_lock lock(mutex_);
      // Batch for a while: one transaction per interval, not per record.
      wake_writer_.wait_for(lock, options_.batch_interval,
                            [&] { return stopping_ || flush_requested_ > done_; });
      if (queue_.empty()) {
        if (stopping_) break;
        continue;
      }
      batch.swap(queue_);
      std::size_t n = 0;
      for (const auto& r : batch) n += r.samples.size();
      queued_samples_ -= n;
    }
    writeBatch(batch);
    {
      std::lock_guard lock(mutex_);
      done_ += batch.size();
    }
    batch.clear();
    written_.notify_all();
    if (options_.max_bytes > 0) enforceRetention();
  }
}

void SqliteArchive::writeBatch(std::deque<Record>& batch) {
  const auto start = std::chrono::steady_clock::now();
  const std::set<std::string> known_before = known_;
  try {
    SQLite::Transaction tx(*writer_db_);
    for (const auto& r : batch) apply(r);
    tx.commit();
  } catch (const std::exception& e) {
    known_ = known_before;  // the transaction rolled back
    failBatch(batch, e.what());
    return;
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::lock_guard lock(mutex_);
  write_latency_.add(seconds);
  ++batches_;
  for (const auto& r : batch) {
    auto it = live_.find(r.id);
    if (r.kind == Kind::kEnd && it != live_.end() && it->second.error.empty()) it->second.end_written = true;
    if (r.kind != Kind::kSamples) continue;
    samples_written_ += r.samples.size();
    if (it != live_.end()) it->second.stored += r.samples.size();
  }
  for (const auto& r : batch)
    if (r.kind == Kind::kRemove) deleted_.erase(r.id);
}

void SqliteArchive::failBatch(const std::deque<Record>& batch, const std::string& message) {
  log::error("archive_write_failed", {{"dir", options_.dir.string()}, {"records", batch.size()}, {"error", message}});
  std::lock_guard lock(mutex_);
  ++errors_;
  last_error_ = "archive write failed: " + message;
  for (const auto& r : batch) {
    auto it = live_.find(r.id);
    if (it == live_.end()) continue;
    if (it->second.error.empty()) it->second.error = last_error_;
    it->second.dropped += r.samples.size();
    samples_dropped_ += r.samples.size();
  }
}

void SqliteArchive::apply(const Record& r) {
  SQLite::Database& db = *writer_db_;
  if (r.kind != Kind::kStart && r.kind != Kind::kRemove && !known_.count(r.id)) return;
  {
    // Records of a run whose earlier writes failed are dropped: no half-recorded runs
    // appear as if they were whole.
    std::lock_guard lock(mutex_);
    if (auto it = live_.find(r.id); it != live_.end() && !it->second.error.empty() && r.kind != Kind::kRemove)
      return;
  }
  switch (r.kind) {
    case Kind::kStart: {
      SQLite::Statement q(db,
                          "INSERT INTO runs (id, created_at, state, reason, t, steps, describe, replay_of, brief) "
                          "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
      SQLite::bind(q, r.id,
                   r.json.value("created_at", unixNow()),
                   r.json.value("state", "running"),
                   r.json.value("reason", ""),
                   r.json.value("t", 0.0),
                   r.json.value("steps", std::int64_t{0}),
                   io::toText(r.json),
                   r.json.value("replay_of", ""),
                   io::toText(briefOf(r.json)));
      q.exec();
      known_.insert(r.id);
      break;
    }
    case Kind::kCommand: {
      SQLite::Statement q(db, "INSERT OR REPLACE INTO commands (run_id, seq, command) VALUES (?, ?, ?)");
      SQLite::bind(q, r.id, r.json.value("seq", std::int64_t{0}), io::toText(r.json));
      q.exec();
      break;
    }
    case Kind::kState: {
      SQLite::Statement q(db, "INSERT INTO transitions (run_id, at, state, reason, t, steps) VALUES (?, ?, ?, ?, ?, ?)");
      SQLite::bind(q, r.id,
                   r.json.value("at", unixNow()),
                   r.json.value("state", ""),
                   r.json.value("reason", ""),
                   r.json.value("t", 0.0),
                   r.json.value("steps", std::int64_t{0}));
      q.exec();
      SQLite::Statement u(db, "UPDATE runs SET state = ?, reason = ? WHERE id = ?");
      SQLite::bind(u, r.json.value("state", ""), r.json.value("reason", ""), r.id);
      u.exec();
      break;
    }
    case Kind::kSamples: {
      if (r.samples.empty()) break;
      std::string blob;
      encodeSamples(r.samples, blob);
      SQLite::Statement q(db,
                          "INSERT OR REPLACE INTO sample_chunks (run_id, first_step, last_step, t_first, t_last, count, data) "
                          "VALUES (?, ?, ?, ?, ?, ?, ?)");
      SQLite::bind(q, r.id,
                   static_cast<std::int64_t>(r.samples.front().step),
                   static_cast<std::int64_t>(r.samples.back().step),
                   r.samples.front().t,
                   r.samples.back().t,
                   static_cast<std::int64_t>(r.samples.size()));
      q.bind(7, blob.data(), static_cast<int>(blob.size()));
      q.exec();
      // The run's position is its last stored sample: where an interrupted run ends.
      SQLite::Statement u(db, "UPDATE runs SET samples_stored = samples_stored + ?, t = ?, steps = ? WHERE id = ?");
      SQLite::bind(u, static_cast<std::int64_t>(r.samples.size()),
                   r.samples.back().t,
                   static_cast<std::int64_t>(r.samples.back().step),
                   r.id);
      u.exec();
      break;
    }
    case Kind::kEnd: {
      SQLite::Statement q(db,
                          "UPDATE runs SET describe = ?, state = ?, reason = ?, t = ?, steps = ?, ended_at = ?, brief = ? "
                          "WHERE id = ?");
      SQLite::bind(q, io::toText(r.json),
                   r.json.value("state", "finished"),
                   r.json.value("reason", ""),
                   r.json.value("t", 0.0),
                   r.json.value("steps", std::int64_t{0}),
                   unixNow(),
                   io::toText(briefOf(r.json)),
                   r.id);
      q.exec();
      break;
    }
    case Kind::kRemove: {
      SQLite::Statement q(db, "DELETE FROM runs WHERE id = ?");
      q.bind(1, r.id);
      q.exec();
      known_.erase(r.id);
      break;
    }
  }
}

void SqliteArchive::enforceRetention() {
  const auto now = std::chrono::steady_clock::now();
  if (now - retention_checked_ < options_.retention_interval) return;
  retention_checked_ = now;
  try {
    auto usedBytes = [&] {
      const std::int64_t page = writer_db_->execAndGet("PRAGMA page_size").getInt64();
      const std::int64_t pages = writer_db_->execAndGet("PRAGMA page_count").getInt64();
      const std::int64_t free_pages = writer_db_->execAndGet("PRAGMA freelist_count").getInt64();
      return static_cast<std::uint64_t>((pages - free_pages) * page);
    };
    if (usedBytes() <= options_.max_bytes) return;
    // Oldest ended runs go first, until the archive is at 90 % of its limit; live runs
    // (this process's, still recording) are never deleted.
    const std::uint64_t target = options_.max_bytes / 10 * 9;
    std::uint64_t removed = 0;
    while (usedBytes() > target) {
      SQLite::Statement oldest(*writer_db_,
                               "SELECT id FROM runs WHERE state NOT IN ('running', 'paused') ORDER BY created_at LIMIT 1");
      if (!oldest.executeStep()) break;
      const std::string id = oldest.getColumn(0).getString();
      SQLite::Statement del(*writer_db_, "DELETE FROM runs WHERE id = ?");
      del.bind(1, id);
      del.exec();
      known_.erase(id);
      ++removed;
    }
    writer_db_->exec("PRAGMA incremental_vacuum");
    if (removed > 0)
      log::info("archive_retention", {{"deleted_runs", removed}, {"max_bytes", options_.max_bytes}});
    std::lock_guard lock(mutex_);
    retention_deleted_ += removed;
  } catch (const std::exception& e) {
    std::lock_guard lock(mutex_);
    ++errors_;
    last_error_ = std::string("archive retention failed: ") + e.what();
  }
}

// ---- reading --------------------------------------------------------------------------

json SqliteArchive::statusJson(const std::string& db_state, const RunStatus* live, std::uint64_t stored,
                               std::uint64_t dropped, const std::string& error) const {
  std::string state;
  if (live && !live->error.empty()) state = "failed";
  else if (!error.empty()) state = "failed";
  else if (live && !live->end_written) state = "recording";
  else if (db_state == "interrupted" || (isLiveState(db_state) && !server_running_)) state = "interrupted";
  else if (isLiveState(db_state)) state = "recording";
  else state = "complete";
  json j = {{"state", state}, {"samples_stored", stored}, {"samples_dropped", dropped}};
  const std::string& message = live && !live->error.empty() ? live->error : error;
  if (!message.empty()) j["error"] = message;
  return j;
}

json SqliteArchive::status(const std::string& id) const {
  std::lock_guard lock(mutex_);
  auto it = live_.find(id);
  if (it == live_.end()) return statusJson("", nullptr, 0, 0, "");
  return statusJson("", &it->second, it->second.stored, it->second.dropped, "");
}

std::optional<json> SqliteArchive::runJson(const std::string& id) const {
  {
    std::lock_guard lock(mutex_);
    if (deleted_.count(id)) return std::nullopt;
  }
  std::string describe_text, error;
  RunPosition row;
  std::int64_t stored = 0, dropped = 0, commands = 0;
  {
    std::lock_guard lock(reader_mutex_);
    SQLite::Statement q(*reader_db_,
                        "SELECT describe, state, reason, t, steps, ended_at IS NOT NULL, samples_stored, samples_dropped, "
                        "archive_error, (SELECT COUNT(*) FROM commands WHERE run_id = runs.id) FROM runs WHERE id = ?");
    q.bind(1, id);
    if (!q.executeStep()) return std::nullopt;
    describe_text = q.getColumn(0).getString();
    row = {q.getColumn(1).getString(), q.getColumn(2).getString(), q.getColumn(3).getDouble(),
           q.getColumn(4).getInt64(), q.getColumn(5).getInt() != 0};
    stored = q.getColumn(6).getInt64();
    dropped = q.getColumn(7).getInt64();
    error = q.getColumn(8).getString();
    commands = q.getColumn(9).getInt64();
  }
  json run = json::parse(describe_text, nullptr, false);
  if (run.is_discarded()) run = {{"id", id}};
  // Without a final description (the run is live, or the process died first) the run is
  // what its rows say, up to its last stored sample.
  const bool interrupted = overlayPosition(run, row, server_running_);
  if (interrupted || !row.ended) run["commands"] = commands;
  if (interrupted) run["metrics"] = nullptr;
  const std::uint64_t every = run.contains("archive") && run["archive"].is_object()
                                  ? run["archive"].value("every_steps", std::uint64_t{1})
                                  : 1;
  const RunStatus* live = nullptr;
  RunStatus live_copy;
  {
    std::lock_guard lock(mutex_);
    if (auto it = live_.find(id); it != live_.end()) {
      live_copy = it->second;
      live = &live_copy;
    }
  }
  json status = statusJson(row.state, live, static_cast<std::uint64_t>(stored), static_cast<std::uint64_t>(dropped), error);
  status["every_steps"] = every;
  run["archive"] = std::move(status);
  markArchived(run);
  return run;
}

std::optional<json> SqliteArchive::describe(const std::string& id) const { return runJson(id); }

bool SqliteArchive::contains(const std::string& id) const {
  {
    std::lock_guard lock(mutex_);
    if (deleted_.count(id)) return false;
    if (live_.count(id)) return true;  // its start record may still be queued
  }
  std::lock_guard lock(reader_mutex_);
  SQLite::Statement q(*reader_db_, "SELECT 1 FROM runs WHERE id = ?");
  q.bind(1, id);
  return q.executeStep();
}

std::vector<json> SqliteArchive::briefs() const {
  // One query over the stored briefs; a run's row (state, reason, t, steps) is newer than
  // its brief until the run has ended, as in runJson().
  std::vector<json> out;
  std::vector<std::string> without_brief;  // runs archived before schema version 3
  {
    std::lock_guard lock(reader_mutex_);
    SQLite::Statement q(*reader_db_,
                        "SELECT id, brief, state, reason, t, steps, ended_at IS NOT NULL FROM runs ORDER BY created_at");
    while (q.executeStep()) {
      const std::string id = q.getColumn(0).getString();
      const std::string text = q.getColumn(1).getString();
      if (text.empty()) {
        without_brief.push_back(id);
        continue;
      }
      json brief = json::parse(text, nullptr, false);
      if (brief.is_discarded()) brief = {{"id", id}};
      overlayPosition(brief,
                      {q.getColumn(2).getString(), q.getColumn(3).getString(), q.getColumn(4).getDouble(),
                       q.getColumn(5).getInt64(), q.getColumn(6).getInt() != 0},
                      server_running_);
      brief["archived"] = true;
      out.push_back(std::move(brief));
    }
  }
  {
    std::lock_guard lock(mutex_);
    std::erase_if(out, [&](const json& b) { return deleted_.count(b.value("id", "")) > 0; });
  }
  for (const auto& id : without_brief) {
    auto run = runJson(id);
    if (!run) continue;
    json brief = briefOf(*run);
    brief["archived"] = true;
    out.push_back(std::move(brief));
  }
  if (!without_brief.empty())
    std::stable_sort(out.begin(), out.end(), [](const json& a, const json& b) {
      return a.value("created_at", 0.0) < b.value("created_at", 0.0);
    });
  return out;
}

std::optional<json> SqliteArchive::commands(const std::string& id) const {
  if (!runJson(id)) return std::nullopt;
  json list = json::array();
  std::lock_guard lock(reader_mutex_);
  SQLite::Statement q(*reader_db_, "SELECT command FROM commands WHERE run_id = ? ORDER BY seq");
  q.bind(1, id);
  while (q.executeStep()) list.push_back(json::parse(q.getColumn(0).getString(), nullptr, false));
  return list;
}

std::optional<std::vector<sim::Sample>> SqliteArchive::loadSamples(const std::string& id, double from,
                                                                   double to) const {
  {
    std::lock_guard lock(mutex_);
    if (deleted_.count(id)) return std::nullopt;
  }
  std::lock_guard lock(reader_mutex_);
  SQLite::Statement exists(*reader_db_, "SELECT 1 FROM runs WHERE id = ?");
  exists.bind(1, id);
  if (!exists.executeStep()) return std::nullopt;
  std::vector<sim::Sample> out;
  SQLite::Statement q(*reader_db_,
                      "SELECT data FROM sample_chunks WHERE run_id = ? AND t_last >= ? AND t_first <= ? ORDER BY first_step");
  SQLite::bind(q, id, from, to);
  while (q.executeStep()) {
    const SQLite::Column data = q.getColumn(0);
    decodeSamples(data.getBlob(), static_cast<std::size_t>(data.getBytes()), out);
  }
  return out;
}

std::optional<io::SampleSet> SqliteArchive::samples(const std::string& id, const engine::SampleQuery& query) const {
  auto run = runJson(id);
  if (!run) return std::nullopt;
  auto all = loadSamples(id, query.from, query.to);
  if (!all) return std::nullopt;
  const json& archive = (*run)["archive"];
  const std::uint64_t archive_every = std::max<std::uint64_t>(1, archive.value("every_steps", std::uint64_t{1}));
  const std::uint64_t history_every =
      run->contains("history") && (*run)["history"].is_object()
          ? std::max<std::uint64_t>(1, (*run)["history"].value("every_steps", archive_every))
          : archive_every;
  // By default the run's history rate, so an archived run answers as it did while in
  // memory; when that rate is not a multiple of the archive's, all that was archived.
  engine::SampleQuery effective = query;
  if (!query.full_archive && history_every % archive_every == 0) effective.step_multiple = history_every;
  io::SampleSet set{"archive", archive.value("samples_stored", std::uint64_t{0}), std::nullopt,
                    std::max(archive_every, effective.step_multiple), {}};
  engine::SamplePicker picker(effective);
  for (const auto& s : *all)
    if (picker.wants(s)) set.samples.push_back(s);
  return set;
}

bool SqliteArchive::remove(const std::string& id) {
  if (!contains(id)) return false;
  if (options_.mode == OpenMode::kMaintain) {
    SQLite::Statement del(*writer_db_, "DELETE FROM runs WHERE id = ?");
    del.bind(1, id);
    del.exec();
    writer_db_->exec("PRAGMA incremental_vacuum");
    return true;
  }
  if (options_.mode == OpenMode::kReadOnly) throw ArchiveError("the archive was opened read-only");
  {
    std::lock_guard lock(mutex_);
    deleted_.insert(id);
    live_.erase(id);
  }
  enqueue({Kind::kRemove, id, nullptr, {}});
  return true;
}

json SqliteArchive::stats() const {
  std::uint64_t bytes = 0;
  std::int64_t runs = 0;
  try {
    std::lock_guard lock(reader_mutex_);
    const std::int64_t page = reader_db_->execAndGet("PRAGMA page_size").getInt64();
    const std::int64_t pages = reader_db_->execAndGet("PRAGMA page_count").getInt64();
    bytes = static_cast<std::uint64_t>(page * pages);
    runs = reader_db_->execAndGet("SELECT COUNT(*) FROM runs").getInt64();
  } catch (const std::exception&) {
    // the figures stay 0; stats must not fail because the disk does
  }
  std::lock_guard lock(mutex_);
  json j = {{"dir", options_.dir.string()},
            {"runs", runs},
            {"bytes", bytes},
            {"max_bytes", options_.max_bytes},
            {"queue_records", queue_.size()},
            {"queue_samples", queued_samples_},
            {"max_queue_samples", options_.max_queue_samples},
            {"samples_written", samples_written_},
            {"samples_dropped", samples_dropped_},
            {"batches", batches_},
            {"errors", errors_},
            {"retention_deleted", retention_deleted_},
            {"write_latency", {{"p50", write_latency_.quantile(0.5)},
                               {"p99", write_latency_.quantile(0.99)},
                               {"max", write_latency_.max()}}}};
  if (!last_error_.empty()) j["last_error"] = last_error_;
  return j;
}

engine::LatenessHistogram SqliteArchive::writeLatency() const {
  std::lock_guard lock(mutex_);
  return write_latency_;
}

}  // namespace amsim::archive
