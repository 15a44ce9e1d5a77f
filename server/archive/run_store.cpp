#include "server/archive/run_store.hpp"

#include "server/archive/control_codec.hpp"
#include "server/archive/listing_sql.hpp"
#include "server/archive/run_views.hpp"
#include "server/archive/sample_codec.hpp"
#include "server/engine/run_record.hpp"
#include "server/io/json_text.hpp"

#include <SQLiteCpp/Transaction.h>
#include <SQLiteCpp/VariadicBind.h>

namespace amsim::archive {

using engine::unixNow;
using nlohmann::json;

RunStore::RunStore(std::unique_ptr<SQLite::Database> db)
    : db_(std::move(db)),
      insert_run_(*db_,
                  "INSERT INTO runs (id, created_at, state, reason, t, steps, describe, replay_of, brief) "
                  "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)"),
      put_command_(*db_, "INSERT OR REPLACE INTO commands (run_id, seq, command) VALUES (?, ?, ?)"),
      add_transition_(*db_, "INSERT INTO transitions (run_id, at, state, reason, t, steps) VALUES (?, ?, ?, ?, ?, ?)"),
      set_state_(*db_, "UPDATE runs SET state = ?, reason = ? WHERE id = ?"),
      add_chunk_(*db_,
                 "INSERT OR REPLACE INTO sample_chunks (run_id, first_step, last_step, t_first, t_last, count, data, "
                 "coordinates) VALUES (?, ?, ?, ?, ?, ?, ?, ?)"),
      set_position_(*db_, "UPDATE runs SET samples_stored = samples_stored + ?, t = ?, steps = ?, coordinates = ? WHERE id = ?"),
      end_run_(*db_,
               "UPDATE runs SET describe = ?, state = ?, reason = ?, t = ?, steps = ?, ended_at = ?, brief = ? "
               "WHERE id = ?"),
      delete_run_(*db_, "DELETE FROM runs WHERE id = ?"),
      oldest_ended_(*db_,
                    "SELECT id FROM runs WHERE state NOT IN ('running', 'paused') ORDER BY created_at LIMIT 1"),
      has_run_(*db_, "SELECT 1 FROM runs WHERE id = ?"),
      read_run_(*db_,
                "SELECT describe, state, reason, t, steps, ended_at IS NOT NULL, samples_stored, samples_dropped, "
                "archive_error, (SELECT COUNT(*) FROM commands WHERE run_id = runs.id), backfilled, coordinates FROM runs "
                "WHERE id = ?"),
      read_briefs_(*db_, "SELECT id, brief, state, reason, t, steps, ended_at IS NOT NULL FROM runs ORDER BY created_at"),
      read_commands_(*db_, "SELECT command FROM commands WHERE run_id = ? ORDER BY seq"),
      read_chunks_(*db_,
                   "SELECT data, coordinates FROM sample_chunks WHERE run_id = ? AND t_last >= ? AND t_first <= ? "
                   "ORDER BY first_step"),
      add_control_chunk_(*db_, "INSERT OR REPLACE INTO control_chunks (run_id, first_step, count, data) VALUES (?, ?, ?, ?)"),
      read_control_chunks_(*db_, "SELECT data, count FROM control_chunks WHERE run_id = ? ORDER BY first_step"),
      add_gap_(*db_, "INSERT OR REPLACE INTO sample_gaps (run_id, first_step, last_step, count) VALUES (?, ?, ?, ?)"),
      count_dropped_(*db_, "UPDATE runs SET samples_dropped = samples_dropped + ? WHERE id = ?"),
      close_gap_(*db_, "DELETE FROM sample_gaps WHERE run_id = ? AND first_step = ? AND last_step = ? AND error = ''"),
      count_backfilled_(*db_,
                        "UPDATE runs SET samples_stored = samples_stored + ?, backfilled = backfilled + ? WHERE id = ?"),
      refuse_gap_(*db_, "UPDATE sample_gaps SET error = ? WHERE run_id = ? AND first_step = ?"),
      set_error_(*db_, "UPDATE runs SET archive_error = ? WHERE id = ? AND archive_error = ''"),
      read_gaps_(*db_, "SELECT first_step, last_step, count, error FROM sample_gaps WHERE run_id = ? ORDER BY first_step"),
      runs_to_backfill_(*db_,
                        "SELECT DISTINCT g.run_id FROM sample_gaps g JOIN runs r ON r.id = g.run_id "
                        "WHERE g.error = '' AND r.ended_at IS NOT NULL"),
      read_chunks_by_step_(*db_,
                           "SELECT data, coordinates FROM sample_chunks WHERE run_id = ? AND last_step >= ? AND first_step <= ? "
                           "ORDER BY first_step") {}

RunStore::~RunStore() = default;

// ---- writing --------------------------------------------------------------------------

namespace {

// Where a description or a transition says the run is; the row takes it as its position.
RunPosition reportedPosition(const json& record, const char* default_state) {
  return {record.value("state", default_state), record.value("reason", ""), record.value("t", 0.0),
          record.value("steps", std::int64_t{0})};
}

}  // namespace

void RunStore::insertRun(const std::string& id, const json& describe) {
  const RunPosition at = reportedPosition(describe, "running");
  auto q = insert_run_.use();
  SQLite::bind(*q, id, describe.value("created_at", unixNow()), at.state, at.reason, at.t, at.steps,
               io::toText(describe),
               describe.value("replay_of", ""),
               io::toText(briefOf(describe)));
  q->exec();
}

void RunStore::putCommand(const std::string& id, const json& command) {
  auto q = put_command_.use();
  SQLite::bind(*q, id, command.value("seq", std::int64_t{0}), io::toText(command));
  q->exec();
}

void RunStore::addTransition(const std::string& id, const json& transition) {
  const RunPosition to = reportedPosition(transition, "");
  {
    auto q = add_transition_.use();
    SQLite::bind(*q, id, transition.value("at", unixNow()), to.state, to.reason, to.t, to.steps);
    q->exec();
  }
  auto u = set_state_.use();
  SQLite::bind(*u, to.state, to.reason, id);
  u->exec();
}

void RunStore::insertChunk(const std::string& id, const sim::Sample* first, std::size_t n) {
  thread_local std::string blob;
  encodeSamples(first, n, blob);
  auto q = add_chunk_.use();
  SQLite::bind(*q, id, static_cast<std::int64_t>(first->step), static_cast<std::int64_t>(first[n - 1].step), first->t,
               first[n - 1].t, static_cast<std::int64_t>(n));
  q->bind(7, blob.data(), static_cast<int>(blob.size()));
  q->bind(8, static_cast<int>(first->xi.size()));  // the layout's size (encodeSamples checked them all)
  q->exec();
}

void RunStore::addSampleChunk(const std::string& id, const std::vector<sim::Sample>& samples) {
  if (samples.empty()) return;
  insertChunk(id, samples.data(), samples.size());
}

void RunStore::addPosition(const std::string& id, std::uint64_t samples, double t, std::uint64_t steps,
                           int coordinates) {
  // The run's position is its last stored sample: where an interrupted run ends. The
  // coordinate count rides along (it never changes within a run), so it costs no UPDATE.
  auto u = set_position_.use();
  SQLite::bind(*u, static_cast<std::int64_t>(samples), t, static_cast<std::int64_t>(steps), coordinates, id);
  u->exec();
}

void RunStore::addGap(const std::string& id, const engine::SampleGap& gap) {
  {
    auto q = add_gap_.use();
    SQLite::bind(*q, id, static_cast<std::int64_t>(gap.first_step), static_cast<std::int64_t>(gap.last_step),
                 static_cast<std::int64_t>(gap.samples));
    q->exec();
  }
  auto u = count_dropped_.use();
  SQLite::bind(*u, static_cast<std::int64_t>(gap.samples), id);
  u->exec();
}

bool RunStore::fillGap(const std::string& id, const engine::SampleGap& gap, const std::vector<sim::Sample>& samples) {
  {
    auto q = close_gap_.use();
    SQLite::bind(*q, id, static_cast<std::int64_t>(gap.first_step), static_cast<std::int64_t>(gap.last_step));
    if (q->exec() == 0) return false;  // deleted, or filled or refused already
  }
  // Chunks of at most 512 samples, like a session's.
  constexpr std::size_t kFillChunk = 512;
  for (std::size_t i = 0; i < samples.size(); i += kFillChunk)
    insertChunk(id, samples.data() + i, std::min(kFillChunk, samples.size() - i));
  auto u = count_backfilled_.use();
  SQLite::bind(*u, static_cast<std::int64_t>(samples.size()), static_cast<std::int64_t>(samples.size()), id);
  u->exec();
  return true;
}

void RunStore::refuseGap(const std::string& id, const engine::SampleGap& gap, const std::string& reason) {
  auto q = refuse_gap_.use();
  SQLite::bind(*q, reason.empty() ? std::string("refused") : reason, id, static_cast<std::int64_t>(gap.first_step));
  q->exec();
}

void RunStore::setArchiveError(const std::string& id, const std::string& error) {
  auto q = set_error_.use();
  SQLite::bind(*q, error, id);
  q->exec();
}

void RunStore::endRun(const std::string& id, const json& describe) {
  const RunPosition at = reportedPosition(describe, "finished");
  auto q = end_run_.use();
  SQLite::bind(*q, io::toText(describe), at.state, at.reason, at.t, at.steps, unixNow(), io::toText(briefOf(describe)),
               id);
  q->exec();
}

void RunStore::deleteRun(const std::string& id) {
  auto q = delete_run_.use();
  q->bind(1, id);
  q->exec();
}

void RunStore::releaseFreePages() { db_->exec("PRAGMA incremental_vacuum"); }

std::size_t RunStore::markLiveRunsInterrupted() {
  SQLite::Transaction tx(*db_);
  // A live run's row is brought up to its chunks only every few seconds: its position and
  // count are its chunks' (the last one committed is where it was interrupted).
  db_->exec(
      "UPDATE runs SET "
      "samples_stored = (SELECT COALESCE(SUM(count), 0) FROM sample_chunks WHERE run_id = runs.id), "
      "t = COALESCE((SELECT t_last FROM sample_chunks WHERE run_id = runs.id ORDER BY first_step DESC LIMIT 1), t), "
      "steps = COALESCE((SELECT last_step FROM sample_chunks WHERE run_id = runs.id ORDER BY first_step DESC LIMIT 1), "
      "steps), "
      "coordinates = COALESCE((SELECT NULLIF(coordinates, 0) FROM sample_chunks WHERE run_id = runs.id LIMIT 1), "
      "coordinates) "
      "WHERE state IN ('running', 'paused')");
  SQLite::Statement live(*db_, "SELECT id, t, steps FROM runs WHERE state IN ('running', 'paused')");
  SQLite::Statement update(*db_, "UPDATE runs SET state = 'interrupted', reason = ?, ended_at = ? WHERE id = ?");
  SQLite::Statement transition(*db_,
                               "INSERT INTO transitions (run_id, at, state, reason, t, steps) VALUES (?, ?, 'interrupted', ?, ?, ?)");
  const double now = unixNow();
  std::size_t interrupted = 0;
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
    ++interrupted;
  }
  tx.commit();
  return interrupted;
}

std::set<std::string> RunStore::runIds() {
  std::set<std::string> ids;
  SQLite::Statement q(*db_, "SELECT id FROM runs");
  while (q.executeStep()) ids.insert(q.getColumn(0).getString());
  return ids;
}

std::optional<std::string> RunStore::oldestEndedRun() {
  auto q = oldest_ended_.use();
  if (!q->executeStep()) return std::nullopt;
  return q->getColumn(0).getString();
}

// ---- reading --------------------------------------------------------------------------

namespace {

RunPosition positionAt(SQLite::Statement& q, int first_column) {
  return {q.getColumn(first_column).getString(), q.getColumn(first_column + 1).getString(),
          q.getColumn(first_column + 2).getDouble(), q.getColumn(first_column + 3).getInt64(),
          q.getColumn(first_column + 4).getInt() != 0};
}

}  // namespace

bool RunStore::hasRun(const std::string& id) {
  auto q = has_run_.use();
  q->bind(1, id);
  return q->executeStep();
}

std::optional<StoredRun> RunStore::run(const std::string& id) {
  auto q = read_run_.use();
  q->bind(1, id);
  if (!q->executeStep()) return std::nullopt;
  StoredRun run;
  run.describe = q->getColumn(0).getString();
  run.position = positionAt(*q, 1);
  run.samples_stored = q->getColumn(6).getInt64();
  run.samples_dropped = q->getColumn(7).getInt64();
  run.archive_error = q->getColumn(8).getString();
  run.commands = q->getColumn(9).getInt64();
  run.backfilled = q->getColumn(10).getInt64();
  run.coordinates = q->getColumn(11).getInt();
  run.gaps = gaps(id);
  return run;
}

std::vector<StoredBrief> RunStore::briefs() {
  std::vector<StoredBrief> out;
  auto q = read_briefs_.use();
  while (q->executeStep()) out.push_back({q->getColumn(0).getString(), q->getColumn(1).getString(), positionAt(*q, 2)});
  return out;
}

std::vector<StoredBrief> RunStore::selectBriefs(const engine::SessionListQuery& query, const std::string& excluded_ids,
                                                bool server_running) {
  // Built per call (filters vary); preparing it costs far less than the rows it saves.
  const ListingSql where = listingWhere(query.filter, query.after, query.newest_first, excluded_ids, server_running);
  std::string text = "SELECT id, brief, state, reason, t, steps, ended_at IS NOT NULL FROM runs" + where.where +
                     listingOrder(query.newest_first);
  if (query.limit || query.offset) text += " LIMIT " + (query.limit ? std::to_string(*query.limit) : std::string("-1"));
  if (query.offset) text += " OFFSET " + std::to_string(query.offset);
  SQLite::Statement q(*db_, text);
  where.bind(q);
  std::vector<StoredBrief> out;
  while (q.executeStep()) out.push_back({q.getColumn(0).getString(), q.getColumn(1).getString(), positionAt(q, 2)});
  return out;
}

std::int64_t RunStore::countBriefs(const engine::SessionFilter& filter, const std::string& excluded_ids,
                                   bool server_running) {
  const ListingSql where = listingWhere(filter, std::nullopt, false, excluded_ids, server_running);
  SQLite::Statement q(*db_, "SELECT COUNT(*) FROM runs" + where.where);
  where.bind(q);
  q.executeStep();
  return q.getColumn(0).getInt64();
}

std::vector<std::string> RunStore::commandTexts(const std::string& id) {
  std::vector<std::string> out;
  auto q = read_commands_.use();
  q->bind(1, id);
  while (q->executeStep()) out.push_back(q->getColumn(0).getString());
  return out;
}

void RunStore::addControlChunk(const std::string& id, const std::vector<engine::AppliedControl>& controls) {
  if (controls.empty()) return;
  std::string blob;
  encodeControls(controls, blob);
  auto q = add_control_chunk_.use();
  SQLite::bind(*q, id, static_cast<std::int64_t>(controls.front().step), static_cast<std::int64_t>(controls.size()));
  q->bind(4, blob.data(), static_cast<int>(blob.size()));
  q->exec();
}

std::vector<engine::AppliedControl> RunStore::controls(const std::string& id) {
  std::vector<engine::AppliedControl> out;
  auto q = read_control_chunks_.use();
  q->bind(1, id);
  while (q->executeStep()) {
    const SQLite::Column data = q->getColumn(0);
    decodeControls(data.getBlob(), static_cast<std::size_t>(data.getBytes()),
                   static_cast<std::size_t>(q->getColumn(1).getInt64()), out);
  }
  return out;
}

std::vector<sim::Sample> RunStore::samplesBetween(const std::string& id, double from, double to) {
  std::vector<sim::Sample> out;
  auto q = read_chunks_.use();
  SQLite::bind(*q, id, from, to);
  while (q->executeStep()) {
    const SQLite::Column data = q->getColumn(0);
    decodeSamples(data.getBlob(), static_cast<std::size_t>(data.getBytes()), q->getColumn(1).getInt(), out);
  }
  return out;
}

std::vector<engine::SampleGap> RunStore::gaps(const std::string& id) {
  std::vector<engine::SampleGap> out;
  auto q = read_gaps_.use();
  q->bind(1, id);
  while (q->executeStep())
    out.push_back({static_cast<std::uint64_t>(q->getColumn(0).getInt64()),
                   static_cast<std::uint64_t>(q->getColumn(1).getInt64()),
                   static_cast<std::uint64_t>(q->getColumn(2).getInt64()), q->getColumn(3).getString()});
  return out;
}

std::vector<std::string> RunStore::runsToBackfill() {
  std::vector<std::string> out;
  auto q = runs_to_backfill_.use();
  while (q->executeStep()) out.push_back(q->getColumn(0).getString());
  return out;
}

std::vector<sim::Sample> RunStore::samplesBetweenSteps(const std::string& id, std::uint64_t first_step,
                                                       std::uint64_t last_step) {
  std::vector<sim::Sample> out;
  auto q = read_chunks_by_step_.use();
  SQLite::bind(*q, id, static_cast<std::int64_t>(first_step), static_cast<std::int64_t>(last_step));
  while (q->executeStep()) {
    const SQLite::Column data = q->getColumn(0);
    decodeSamples(data.getBlob(), static_cast<std::size_t>(data.getBytes()), q->getColumn(1).getInt(), out);
  }
  std::erase_if(out, [&](const sim::Sample& s) { return s.step < first_step || s.step > last_step; });
  return out;
}

std::int64_t RunStore::pragma(const char* name) { return db_->execAndGet(std::string("PRAGMA ") + name).getInt64(); }

std::uint64_t RunStore::fileBytes() { return static_cast<std::uint64_t>(pragma("page_size") * pragma("page_count")); }

std::uint64_t RunStore::usedBytes() {
  const std::int64_t page = pragma("page_size");
  return static_cast<std::uint64_t>((pragma("page_count") - pragma("freelist_count")) * page);
}

std::pair<std::int64_t, std::int64_t> RunStore::gapCounts() {
  SQLite::Statement q(*db_, "SELECT COALESCE(SUM(error = ''), 0), COALESCE(SUM(error <> ''), 0) FROM sample_gaps");
  q.executeStep();
  return {q.getColumn(0).getInt64(), q.getColumn(1).getInt64()};
}

std::int64_t RunStore::runCount() { return db_->execAndGet("SELECT COUNT(*) FROM runs").getInt64(); }

}  // namespace amsim::archive
