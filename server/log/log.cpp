#include "server/log/log.hpp"

#include <spdlog/async.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

namespace amsim::log {

namespace {

// The logger and its thread pool are created once, on first use (thread-safe static
// initialisation), and never destroyed: simulation workers may still log while the
// process exits, and spdlog's own registry would destroy the pool under them (its
// async logger then throws "thread pool doesn't exist anymore" and aborts the process).
struct Logger {
  std::shared_ptr<spdlog::details::thread_pool> pool;
  std::shared_ptr<spdlog::async_logger> logger;
  std::atomic<Format> format{Format::kText};
};

void applyPattern(spdlog::logger& l, Format format) {
  // The event text carries its own fields; the pattern adds time and level.
  if (format == Format::kJson)
    l.set_pattern(R"({"ts":"%Y-%m-%dT%H:%M:%S.%fZ","level":"%l",%v})", spdlog::pattern_time_type::utc);
  else
    l.set_pattern("%Y-%m-%dT%H:%M:%S.%eZ %-5l %v", spdlog::pattern_time_type::utc);
}

Logger& instance() {
  static Logger* const the = [] {
    auto* l = new Logger;
    l->pool = std::make_shared<spdlog::details::thread_pool>(8192, 1);
    auto sink = std::make_shared<spdlog::sinks::stderr_sink_mt>();
    l->logger = std::make_shared<spdlog::async_logger>("amsim", sink, l->pool,
                                                       spdlog::async_overflow_policy::overrun_oldest);
    applyPattern(*l->logger, Format::kText);
    l->logger->set_level(spdlog::level::info);
    l->logger->flush_on(spdlog::level::trace);  // every line reaches stderr promptly
    return l;
  }();
  return *the;
}

spdlog::level::level_enum toSpd(Level level) {
  switch (level) {
    case Level::kDebug: return spdlog::level::debug;
    case Level::kInfo: return spdlog::level::info;
    case Level::kWarn: return spdlog::level::warn;
    case Level::kError: return spdlog::level::err;
    case Level::kOff: return spdlog::level::off;
  }
  return spdlog::level::info;
}

std::string jsonText(const nlohmann::json& value) {
  return value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

// Text form: a value without quotes unless it needs them.
std::string textValue(const nlohmann::json& v) {
  if (v.is_string()) {
    const auto& s = v.get_ref<const std::string&>();
    const bool plain = !s.empty() && s.find_first_of(" \"=\t\n") == std::string::npos;
    return plain ? s : jsonText(v);
  }
  return jsonText(v);
}

}  // namespace

Level parseLevel(const std::string& name) {
  if (name == "debug") return Level::kDebug;
  if (name == "info") return Level::kInfo;
  if (name == "warn") return Level::kWarn;
  if (name == "error") return Level::kError;
  if (name == "off") return Level::kOff;
  throw std::invalid_argument("log level must be debug, info, warn, error or off, got '" + name + "'");
}

Format parseFormat(const std::string& name) {
  if (name == "text") return Format::kText;
  if (name == "json") return Format::kJson;
  throw std::invalid_argument("log format must be text or json, got '" + name + "'");
}

void configure(Level level, Format format) {
  Logger& l = instance();
  l.format = format;
  applyPattern(*l.logger, format);
  l.logger->set_level(toSpd(level));
}

void shutdown() {
  // Lets the logging thread write what is queued (bounded: a stalled stderr reader must
  // not hold up the exit; its lines are dropped instead).
  Logger& l = instance();
  // A flush request queued behind the last line: once it has left the queue, the single
  // logging thread has finished writing every line before it.
  try {
    l.logger->flush();
  } catch (const std::exception&) {
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  while (l.pool->queue_size() > 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
}

void write(Level level, std::string_view event, const nlohmann::json& fields) {
  Logger& logger = instance();
  const auto spd = toSpd(level);
  if (!logger.logger->should_log(spd)) return;
  std::string line;
  if (logger.format.load() == Format::kJson) {
    line.append("\"event\":").append(jsonText(std::string(event)));
    if (fields.is_object())
      for (const auto& [k, v] : fields.items()) line.append(",").append(jsonText(k)).append(":").append(jsonText(v));
  } else {
    line.append(event);
    if (fields.is_object())
      for (const auto& [k, v] : fields.items()) line.append(" ").append(k).append("=").append(textValue(v));
  }
  try {
    logger.logger->log(spd, spdlog::string_view_t(line));
  } catch (const std::exception&) {
    // A log line is never worth a caller's failure.
  }
}

}  // namespace amsim::log
