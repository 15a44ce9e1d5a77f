// An error a client caused, with the HTTP status it maps to. The same object is sent over
// HTTP and WebSocket: {"error": {"code", "message", "path"}}.
#pragma once

#include <nlohmann/json.hpp>

#include <stdexcept>
#include <string>

namespace amsim::engine {

class ApiError : public std::runtime_error {
 public:
  ApiError(int status, std::string code, const std::string& message, std::string path = "")
      : std::runtime_error(message), status_(status), code_(std::move(code)), path_(std::move(path)) {}
  int status() const { return status_; }
  const std::string& code() const { return code_; }
  const std::string& path() const { return path_; }

 private:
  int status_;
  std::string code_;
  std::string path_;
};

// JSON text of a value that may hold client-supplied strings: invalid UTF-8 is replaced
// instead of throwing (nlohmann's default), so echoing bad input can never fail.
inline std::string toText(const nlohmann::json& value) {
  return value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

// {"error": {"code", "message", "path"}}
inline nlohmann::json errorJson(const std::string& code, const std::string& message,
                                const std::string& path) {
  return {{"error", {{"code", code}, {"message", message}, {"path", path}}}};
}

}  // namespace amsim::engine
