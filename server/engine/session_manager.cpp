#include "server/engine/session_manager.hpp"

#include "server/engine/api_error.hpp"

#include <algorithm>
#include <random>

namespace amsim::engine {

using nlohmann::json;

SessionManager::SessionManager(const EngineConfig& config, ExternalPublisher* publisher)
    : config_(config),
      publisher_(publisher),
      pool_(config.pool),
      started_(std::chrono::steady_clock::now()),
      rate_at_(started_) {}

SessionManager::~SessionManager() { shutdown(); }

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

std::shared_ptr<Session> SessionManager::create(const json& body) {
  SessionSpec spec = parseSessionSpec(body, config_.defaults);
  std::shared_ptr<Session> session;
  {
    std::lock_guard lock(mutex_);
    if (sessions_.size() >= config_.max_sessions) {
      auto ended = std::find_if(order_.begin(), order_.end(), [&](const std::string& id) {
        return isTerminal(sessions_.at(id)->state());
      });
      if (ended == order_.end())
        throw ApiError(429, "too_many_sessions",
                       "the server holds its maximum of " + std::to_string(config_.max_sessions) +
                           " sessions and none has ended; stop or delete one",
                       "");
      sessions_.erase(*ended);
      order_.erase(ended);
    }
    const std::string id = newId();
    session = std::make_shared<Session>(id, std::move(spec), config_.limits, publisher_);
    sessions_.emplace(id, session);
    order_.push_back(id);
  }
  pool_.schedule(session);
  return session;
}

std::shared_ptr<Session> SessionManager::get(const std::string& id) const {
  std::lock_guard lock(mutex_);
  auto it = sessions_.find(id);
  if (it == sessions_.end())
    throw ApiError(404, "unknown_session", "no session with id '" + id + "'", "id");
  return it->second;
}

void SessionManager::remove(const std::string& id) {
  std::shared_ptr<Session> session;
  {
    std::lock_guard lock(mutex_);
    auto it = sessions_.find(id);
    if (it == sessions_.end())
      throw ApiError(404, "unknown_session", "no session with id '" + id + "'", "id");
    session = it->second;
    sessions_.erase(it);
    order_.erase(std::remove(order_.begin(), order_.end(), id), order_.end());
  }
  try {
    if (!isTerminal(session->state())) session->stop();
  } catch (const ApiError&) {
    // it ended on its own in the meantime
  }
  if (publisher_) publisher_->forgetSession(id);
}

json SessionManager::list() const {
  std::vector<std::shared_ptr<Session>> all;
  {
    std::lock_guard lock(mutex_);
    for (const auto& id : order_) all.push_back(sessions_.at(id));
  }
  json out = json::array();
  for (const auto& s : all) out.push_back(s->brief());
  return {{"sessions", out}};
}

json SessionManager::health() const {
  std::size_t n = 0;
  {
    std::lock_guard lock(mutex_);
    n = sessions_.size();
  }
  const double uptime = std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
  return {{"status", "ok"}, {"version", "0.1.0"}, {"uptime", uptime}, {"sessions", n}};
}

json SessionManager::stats() const {
  std::vector<std::shared_ptr<Session>> all;
  {
    std::lock_guard lock(mutex_);
    for (const auto& [id, s] : sessions_) all.push_back(s);
  }
  json by_state = {{"running", 0}, {"paused", 0},   {"finished", 0},
                   {"stopped", 0}, {"diverged", 0}, {"failed", 0}};
  LatenessHistogram lateness;
  std::size_t subscribers = 0;
  for (const auto& s : all) {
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
          {"steps_total", pool_.stepsTotal()},
          {"steps_per_second", steps_per_second},
          {"lateness", {{"batches", lateness.count()},
                        {"p50", lateness.quantile(0.5)},
                        {"p90", lateness.quantile(0.9)},
                        {"p99", lateness.quantile(0.99)},
                        {"max", lateness.max()}}},
          {"clients", telemetry_.clients.load()},
          {"subscriptions", subscribers},
          {"frames_sent", telemetry_.frames_sent.load()},
          {"frames_dropped", telemetry_.frames_dropped.load()},
          {"events_sent", telemetry_.events_sent.load()}};
}

void SessionManager::shutdown() {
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
      } catch (const ApiError&) {
        // ended in the meantime
      }
    }
  }
}

}  // namespace amsim::engine
