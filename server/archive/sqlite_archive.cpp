#include "server/archive/sqlite_archive.hpp"

#include "server/archive/archive_writer.hpp"
#include "server/archive/data_dir_lock.hpp"
#include "server/archive/database.hpp"
#include "server/archive/reader_pool.hpp"
#include "server/archive/run_store.hpp"
#include "server/archive/run_views.hpp"
#include "server/archive/study_store.hpp"

#include <SQLiteCpp/Exception.h>

#include <algorithm>

namespace amsim::archive {

using nlohmann::json;

std::filesystem::path SqliteArchive::databasePath(const std::filesystem::path& dir) { return databaseFile(dir); }

SqliteArchive::SqliteArchive(const ArchiveOptions& options) : options_(options) {
  namespace fs = std::filesystem;
  const std::string dir = options_.dir.string();
  const fs::path file = databaseFile(options_.dir);
  if (options_.mode == OpenMode::kReadOnly) {
    if (!fs::exists(file))
      throw ArchiveError("no archive in " + dir + " (expected " + file.string() + "; is --data-dir right?)");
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

  std::unique_ptr<RunStore> writer_store;
  try {
    if (options_.mode != OpenMode::kReadOnly) {
      // A damaged file is moved aside and what reads back of it rebuilt (a server only:
      // it holds the lock, so no other process is writing the file).
      if (options_.mode == OpenMode::kServer) recovery_ = recoverIfDamaged(file);
      writer_store = std::make_unique<RunStore>(openForWriting(file));
      // This process holds the lock, so runs still live in the database are not.
      if (options_.mode == OpenMode::kServer) interrupted_at_open_ = writer_store->markLiveRunsInterrupted();
    }
    readers_ = std::make_unique<ReaderPool>(file, options_.mode == OpenMode::kReadOnly, options_.max_reader_connections);
    if (options_.mode == OpenMode::kMaintain) maintenance_store_ = std::move(writer_store);
    writer_ = std::make_unique<ArchiveWriter>(options_, std::move(writer_store));
  } catch (const SQLite::Exception& e) {
    throw ArchiveError("cannot open the archive " + file.string() + ": " + e.what());
  } catch (const std::runtime_error& e) {
    throw ArchiveError("cannot open the archive " + file.string() + ": " + e.what());
  }
  writer_->start();
}

SqliteArchive::~SqliteArchive() {
  writer_.reset();  // writes everything queued
}

// ---- recording ------------------------------------------------------------------------

void SqliteArchive::runStarted(const std::string& id, const json& describe) { writer_->runStarted(id, describe); }

void SqliteArchive::commandChanged(const std::string& id, const json& command) { writer_->commandChanged(id, command); }

void SqliteArchive::stateChanged(const std::string& id, const engine::StateTransition& transition) {
  writer_->stateChanged(id, transitionJson(transition));
}

bool SqliteArchive::appendSamples(const std::string& id, std::vector<sim::Sample>&& chunk) {
  return writer_->appendSamples(id, std::move(chunk));
}

void SqliteArchive::sampleGap(const std::string& id, const engine::SampleGap& gap) { writer_->sampleGap(id, gap); }

std::vector<sim::Sample> SqliteArchive::spareChunk() { return writer_->spareChunk(); }

void SqliteArchive::appendControls(const std::string& id, std::vector<engine::AppliedControl>&& chunk) {
  writer_->appendControls(id, std::move(chunk));
}

void SqliteArchive::runEnded(const std::string& id, const json& describe) { writer_->runEnded(id, describe); }

void SqliteArchive::flush() { writer_->flush(); }

// ---- reading --------------------------------------------------------------------------

json SqliteArchive::status(const std::string& id) const {
  // A run this process records answers from memory until its end is written; after
  // that (and for other runs) its row says it all.
  if (const auto recording = writer_->recording(id)) return archiveStatus({}, &*recording, server_running_);
  std::optional<StoredRun> row;
  try {
    auto reader = readers_->acquire();
    row = reader.runs().run(id);
  } catch (const std::exception& e) {
    return {{"state", "failed"}, {"samples_stored", 0}, {"samples_dropped", 0},
            {"error", std::string("cannot read the archive: ") + e.what()}};
  }
  if (!row || writer_->removalPending(id))
    return {{"state", "deleted"}, {"samples_stored", 0}, {"samples_dropped", 0},
            {"error", "the run is no longer in the archive (deleted by retention or by hand)"}};
  return archiveStatus(factsOf(*row), nullptr, server_running_);
}

std::optional<json> SqliteArchive::runJson(const std::string& id) const {
  if (writer_->removalPending(id)) return std::nullopt;
  std::optional<StoredRun> row;
  {
    auto reader = readers_->acquire();
    row = reader.runs().run(id);
  }
  if (!row) return std::nullopt;
  const auto recording = writer_->recording(id);
  return describeStoredRun(id, *row, recording ? &*recording : nullptr, server_running_);
}

std::optional<json> SqliteArchive::describe(const std::string& id) const { return runJson(id); }

bool SqliteArchive::contains(const std::string& id) const {
  if (writer_->removalPending(id)) return false;
  if (writer_->recording(id)) return true;  // its start record may still be queued
  auto reader = readers_->acquire();
  return reader.runs().hasRun(id);
}

std::vector<json> SqliteArchive::briefs() const {
  // One query over the stored briefs; a run's row (state, reason, t, steps) is newer than
  // its brief until the run has ended, as in runJson().
  std::vector<StoredBrief> rows;
  {
    auto reader = readers_->acquire();
    rows = reader.runs().briefs();
  }
  const std::set<std::string> removed = writer_->pendingRemovals();
  std::vector<json> out;
  std::vector<std::string> without_brief;  // runs archived before schema version 3
  for (const auto& row : rows) {
    if (auto brief = listStoredBrief(row, server_running_)) {
      if (!removed.count(row.id)) out.push_back(std::move(*brief));
    } else {
      without_brief.push_back(row.id);
    }
  }
  for (const auto& id : without_brief)
    if (auto run = runJson(id)) out.push_back(briefOfDescribed(*run));
  if (!without_brief.empty())
    std::stable_sort(out.begin(), out.end(), [](const json& a, const json& b) {
      return a.value("created_at", 0.0) < b.value("created_at", 0.0);
    });
  return out;
}

engine::ArchivedBriefs SqliteArchive::listBriefs(const engine::SessionListQuery& query,
                                                 const std::set<std::string>& excluded) const {
  // Runs being deleted are gone already for readers, like the live sessions for this half.
  json left_out = json::array();
  for (const auto& id : excluded) left_out.push_back(id);
  for (const auto& id : writer_->pendingRemovals())
    if (!excluded.count(id)) left_out.push_back(id);
  const std::string left_out_text = left_out.dump();
  std::vector<StoredBrief> rows;
  engine::ArchivedBriefs page;
  {
    auto reader = readers_->acquire();
    rows = reader.runs().selectBriefs(query, left_out_text, server_running_);
    page.total = static_cast<std::uint64_t>(reader.runs().countBriefs(query.filter, left_out_text, server_running_));
  }
  page.briefs.reserve(rows.size());
  for (const auto& row : rows) {
    if (auto brief = listStoredBrief(row, server_running_)) page.briefs.push_back(std::move(*brief));
    else if (auto run = runJson(row.id)) page.briefs.push_back(briefOfDescribed(*run));  // archived before v3
  }
  return page;
}

std::optional<json> SqliteArchive::commands(const std::string& id) const {
  if (!runJson(id)) return std::nullopt;
  json list = json::array();
  auto reader = readers_->acquire();
  for (const auto& text : reader.runs().commandTexts(id)) list.push_back(json::parse(text, nullptr, false));
  return list;
}

std::optional<std::vector<engine::AppliedControl>> SqliteArchive::controls(const std::string& id) const {
  if (!runJson(id)) return std::nullopt;
  auto reader = readers_->acquire();
  return reader.runs().controls(id);
}

std::optional<std::vector<sim::Sample>> SqliteArchive::loadSamples(const std::string& id, double from,
                                                                   double to) const {
  if (writer_->removalPending(id)) return std::nullopt;
  auto reader = readers_->acquire();
  if (!reader.runs().hasRun(id)) return std::nullopt;
  return reader.runs().samplesBetween(id, from, to);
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
                    std::max(archive_every, effective.step_multiple), {}, {}, {}};
  engine::SamplePicker picker(effective);
  for (const auto& s : *all)
    if (picker.wants(s)) set.samples.push_back(s);
  return set;
}

bool SqliteArchive::remove(const std::string& id) {
  if (!contains(id)) return false;
  if (options_.mode == OpenMode::kMaintain) {
    // No server records into this archive: the run goes now, and its pages with it.
    maintenance_store_->deleteRun(id);
    maintenance_store_->releaseFreePages();
    return true;
  }
  if (options_.mode == OpenMode::kReadOnly) throw ArchiveError("the archive was opened read-only");
  writer_->remove(id);
  return true;
}

// ---- backfill ---------------------------------------------------------------------------

std::vector<std::string> SqliteArchive::runsToBackfill() const {
  auto reader = readers_->acquire();
  std::vector<std::string> ids = reader.runs().runsToBackfill();
  std::erase_if(ids, [&](const std::string& id) { return writer_->removalPending(id); });
  return ids;
}

std::vector<engine::SampleGap> SqliteArchive::gaps(const std::string& id) const {
  auto reader = readers_->acquire();
  return reader.runs().gaps(id);
}

std::vector<sim::Sample> SqliteArchive::storedSamples(const std::string& id, std::uint64_t first_step,
                                                      std::uint64_t last_step) const {
  auto reader = readers_->acquire();
  return reader.runs().samplesBetweenSteps(id, first_step, last_step);
}

void SqliteArchive::fillGap(const std::string& id, const engine::SampleGap& gap, std::vector<sim::Sample>&& samples) {
  writer_->fillGap(id, gap, std::move(samples));
}

void SqliteArchive::refuseGap(const std::string& id, const engine::SampleGap& gap, const std::string& reason) {
  writer_->refuseGap(id, gap, reason);
}

json SqliteArchive::stats() const {
  std::uint64_t bytes = 0;
  std::int64_t runs = 0;
  std::pair<std::int64_t, std::int64_t> gaps{0, 0};
  try {
    auto reader = readers_->acquire();
    bytes = reader.runs().fileBytes();
    runs = reader.runs().runCount();
    gaps = reader.runs().gapCounts();
  } catch (const std::exception&) {
    // the figures stay 0; stats must not fail because the disk does
  }
  const ArchiveWriter::Counters c = writer_->counters();
  const engine::LatenessHistogram latency = writer_->writeLatency();
  json j = {{"dir", options_.dir.string()},
            {"runs", runs},
            {"bytes", bytes},
            {"max_bytes", options_.max_bytes},
            {"queue_records", c.queue_records},
            {"queue_samples", c.queue_samples},
            {"max_queue_samples", options_.max_queue_samples},
            {"samples_written", c.samples_written},
            {"samples_dropped", c.samples_dropped},
            {"samples_backfilled", c.samples_backfilled},
            {"runs_tracked", c.runs_tracked},
            {"gaps_open", gaps.first},
            {"gaps_refused", gaps.second},
            {"batches", c.batches},
            {"errors", c.errors},
            {"retention_deleted", c.retention_deleted},
            {"write_latency", {{"p50", latency.quantile(0.5)}, {"p99", latency.quantile(0.99)}, {"max", latency.max()}}}};
  if (!c.last_error.empty()) j["last_error"] = c.last_error;
  if (!c.blocked.empty()) j["blocked"] = c.blocked;
  if (recovery_) j["recovery"] = recovery_->toJson();
  return j;
}

engine::LatenessHistogram SqliteArchive::writeLatency() const { return writer_->writeLatency(); }

// ---- studies ----------------------------------------------------------------------------

void SqliteArchive::studySaved(const engine::StudyRecord& study) { writer_->studySaved(study); }

void SqliteArchive::studyRowsAdded(const std::string& id, std::vector<engine::StudyRow>&& rows) {
  writer_->studyRowsAdded(id, std::move(rows));
}

void SqliteArchive::studyRemoved(const std::string& id) { writer_->studyRemoved(id); }

std::vector<engine::StudyRecord> SqliteArchive::studies() const {
  std::vector<engine::StudyRecord> all;
  {
    auto reader = readers_->acquire();
    all = reader.studies().list();
  }
  const std::set<std::string> removed = writer_->pendingRemovals();
  std::erase_if(all, [&](const engine::StudyRecord& s) { return removed.count(s.id) > 0; });
  return all;
}

std::optional<engine::StudyRecord> SqliteArchive::study(const std::string& id) const {
  if (writer_->removalPending(id)) return std::nullopt;
  auto reader = readers_->acquire();
  return reader.studies().find(id);
}

std::vector<engine::StudyRow> SqliteArchive::studyRows(const std::string& id) const {
  if (writer_->removalPending(id)) return {};
  auto reader = readers_->acquire();
  return reader.studies().rows(id);
}

}  // namespace amsim::archive
