// Structured server logs: one line per event with a level, a UTC timestamp, an event name
// and fields, as JSON lines (for log collectors) or as text (for people), on stderr.
// Backed by an asynchronous spdlog logger that drops the oldest lines rather than block,
// so no simulation or network thread ever waits for a slow stderr reader.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <string_view>

namespace amsim::log {

enum class Level { kDebug, kInfo, kWarn, kError, kOff };
enum class Format { kText, kJson };

// Throws std::invalid_argument naming the accepted values.
Level parseLevel(const std::string& name);
Format parseFormat(const std::string& name);

void configure(Level level, Format format);
// Flushes and stops the logger (end of main).
void shutdown();

void write(Level level, std::string_view event, const nlohmann::json& fields = nlohmann::json::object());
inline void debug(std::string_view e, const nlohmann::json& f = nlohmann::json::object()) { write(Level::kDebug, e, f); }
inline void info(std::string_view e, const nlohmann::json& f = nlohmann::json::object()) { write(Level::kInfo, e, f); }
inline void warn(std::string_view e, const nlohmann::json& f = nlohmann::json::object()) { write(Level::kWarn, e, f); }
inline void error(std::string_view e, const nlohmann::json& f = nlohmann::json::object()) { write(Level::kError, e, f); }

}  // namespace amsim::log
