// Studies on the server (docs/api.md, Studies): a study spec (as `amsim study` takes it)
// is expanded into runs that are computed on the simulation workers, one run per worker
// slot at most, in short slices behind due real-time batches (SimulationPool's background
// tasks), so real-time sessions stay on time. Rows are the CLI's rows byte for byte
// (study::StudyRunStepper). Studies are kept in the run archive (spec, state, rows); a
// study that was running when the server stopped resumes at the next start with only its
// missing rows. Progress goes to subscribed /api/ws clients, at most 4 times a second per
// study, plus one event at every state change.
#pragma once

#include "server/engine/client_channel.hpp"
#include "server/engine/run_archive.hpp"
#include "server/engine/simulation_pool.hpp"
#include "server/study/study_table.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace amsim::engine {

struct StudyLimits {
  std::size_t max_studies = 100;      // kept in memory; the oldest ended one is evicted (stays archived)
  std::uint64_t max_runs = 100000;    // runs of one study
};

// A study's results: the CSV header's columns and the rows so far, by index.
struct StudyResults {
  std::string spec_hash;
  std::string csv;                           // exactly results.csv
  std::vector<std::string> columns;          // as in the CSV header
  std::vector<std::vector<std::string>> rows;  // the fields of each row
};

class StudyService {
 public:
  // Starts a new session from a run's scenario (SessionManager::create with a "study" tag).
  using SessionStarter = std::function<nlohmann::json(const nlohmann::json& body, const nlohmann::json& study)>;

  // Loads the archived studies (newest max_studies ended ones, and every running one,
  // which resumes). `archive` may be null; both must outlive the service.
  StudyService(SimulationPool& pool, RunArchive* archive, const StudyLimits& limits, SessionStarter start_session);
  ~StudyService();
  StudyService(const StudyService&) = delete;
  StudyService& operator=(const StudyService&) = delete;

  // Throws amsim::Error: kInvalidInput naming the spec's field, kLimitReached.
  nlohmann::json create(const nlohmann::json& spec);
  nlohmann::json list() const;                     // {"studies": [brief...]}, newest first
  nlohmann::json describe(const std::string& id) const;  // kNotFound
  StudyResults results(const std::string& id) const;
  nlohmann::json cancel(const std::string& id);    // kConflict "not_running" once ended
  void remove(const std::string& id);               // cancels, forgets (memory and archive)
  // A session of run `run`'s scenario; `body` may set mode and speed.
  nlohmann::json startRunSession(const std::string& id, const std::string& run, const nlohmann::json& body);

  // Progress events for `study` (an id, or "*" for every study, later ones included).
  void subscribe(const std::shared_ptr<ClientChannel>& channel, const std::string& study);
  void unsubscribe(std::uint64_t channel, const std::string& study);
  void unsubscribeAll(std::uint64_t channel);

  // {"running", "total", "runs_done"} for /api/stats and /metrics.
  nlohmann::json stats() const;
  // Stops handing out runs (server shutdown); running studies stay running in the archive.
  void shutdown();

 private:
  struct Study;
  class Slot;
  friend class Slot;
  using Clock = std::chrono::steady_clock;

  std::shared_ptr<Study> findLocked(const std::string& id) const;
  std::shared_ptr<Study> loadArchived(const std::string& id) const;  // null if unknown
  std::shared_ptr<Study> require(const std::string& id) const;       // memory, then archive
  void startSlotsLocked();
  void evictLocked();
  // The next run for a slot: a study and an index; false (and the slot retires) when none.
  bool nextRun(std::shared_ptr<Study>& study, std::uint64_t& index);
  void completeRun(const std::shared_ptr<Study>& study, std::uint64_t index, std::string row);
  void releaseRun(const std::shared_ptr<Study>& study);  // a run dropped (cancelled)
  void endLocked(Study& study, const std::string& state, const std::string& reason);
  void saveLocked(const Study& study);
  nlohmann::json describeLocked(const Study& study) const;
  nlohmann::json briefLocked(const Study& study) const;
  // The event of a study's progress, and who gets it.
  void eventLocked(Study& study, std::vector<std::pair<std::shared_ptr<ClientChannel>, Frame>>& out);
  void deletedEventLocked(const std::string& id, std::vector<std::pair<std::shared_ptr<ClientChannel>, Frame>>& out);
  static void deliver(std::vector<std::pair<std::shared_ptr<ClientChannel>, Frame>>& out);

  SimulationPool& pool_;
  RunArchive* archive_;
  const StudyLimits limits_;
  SessionStarter start_session_;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Study>> studies_;
  std::vector<std::string> order_;  // ids in creation order
  std::size_t cursor_ = 0;          // round robin over running studies
  int slots_ = 0;                   // slot tasks in the pool
  bool stopping_ = false;
  std::uint64_t counter_ = 0;
  std::uint64_t runs_done_ = 0;     // rows computed by this process
  struct Subscriber {
    std::weak_ptr<ClientChannel> channel;
    bool all = false;
    std::set<std::string> studies;
  };
  std::map<std::uint64_t, Subscriber> subscribers_;
};

}  // namespace amsim::engine
