// What the front ends send for an error: an HTTP status and the body
// {"error": {"code", "message", "path"}}, the same object over HTTP and WebSocket.
// amsim::Error (what the engine, the scenario reader and the laws throw) is converted here
// and nowhere else; HttpError is for what only the transport can get wrong (a token, an
// origin, a method, a missing upgrade).
#pragma once

#include "sim/core/error.hpp"

#include <nlohmann/json.hpp>

#include <stdexcept>
#include <string>

namespace amsim::net {

class HttpError : public std::runtime_error {
 public:
  HttpError(int status, std::string code, const std::string& message, std::string path = "")
      : std::runtime_error(message), status_(status), code_(std::move(code)), path_(std::move(path)) {}
  int status() const { return status_; }
  const std::string& code() const { return code_; }
  const std::string& path() const { return path_; }

 private:
  int status_;
  std::string code_;
  std::string path_;
};

// The HTTP status an engine error maps to.
int httpStatus(ErrorKind kind);

// {"error": {"code", "message", "path"}}
nlohmann::json errorJson(const std::string& code, const std::string& message, const std::string& path);
inline nlohmann::json errorJson(const Error& e) { return errorJson(e.code(), e.what(), e.path()); }
inline nlohmann::json errorJson(const HttpError& e) { return errorJson(e.code(), e.what(), e.path()); }

}  // namespace amsim::net
