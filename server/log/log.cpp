#include "server/log/log.hpp"

#include <spdlog/async.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <stdexcept>

namespace amsim::log {

namespace {

std::atomic<Format> g_format{Format::kText};
std::shared_ptr<spdlog::logger> g_logger;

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

std::shared_ptr<spdlog::logger> logger() {
  if (!g_logger) configure(Level::kInfo, Format::kText);
  return g_logger;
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
  g_format = format;
  if (!g_logger) {
    spdlog::init_thread_pool(8192, 1);
    auto sink = std::make_shared<spdlog::sinks::stderr_sink_mt>();
    g_logger = std::make_shared<spdlog::async_logger>("amsim", sink, spdlog::thread_pool(),
                                                      spdlog::async_overflow_policy::overrun_oldest);
  }
  // The event text carries its own fields; the pattern adds time and level.
  if (format == Format::kJson)
    g_logger->set_pattern(R"({"ts":"%Y-%m-%dT%H:%M:%S.%fZ","level":"%l",%v})", spdlog::pattern_time_type::utc);
  else
    g_logger->set_pattern("%Y-%m-%dT%H:%M:%S.%eZ %-5l %v", spdlog::pattern_time_type::utc);
  g_logger->set_level(toSpd(level));
  g_logger->flush_on(spdlog::level::trace);  // every line reaches stderr promptly
}

void shutdown() {
  if (g_logger) g_logger->flush();
  g_logger.reset();
  spdlog::shutdown();
}

void write(Level level, std::string_view event, const nlohmann::json& fields) {
  auto l = logger();
  const auto spd = toSpd(level);
  if (!l->should_log(spd)) return;
  std::string line;
  if (g_format.load() == Format::kJson) {
    line = "\"event\":" + jsonText(std::string(event));
    if (fields.is_object())
      for (const auto& [k, v] : fields.items()) line += "," + jsonText(k) + ":" + jsonText(v);
  } else {
    line = std::string(event);
    if (fields.is_object())
      for (const auto& [k, v] : fields.items()) line += " " + k + "=" + textValue(v);
  }
  l->log(spd, spdlog::string_view_t(line));
}

}  // namespace amsim::log
