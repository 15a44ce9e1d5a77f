// What the front ends send for an error: an HTTP status and the body
// {"error": {"code", "message", "path"}}, the same object over HTTP and WebSocket (where
// it is a frame {"type": "error", "status", "error": {...}}).
// amsim::Error (what the engine, the scenario reader and the laws throw) is converted here
// and nowhere else; HttpError is for what only the transport can get wrong (a token, an
// origin, a method, a missing upgrade).
#pragma once

#include "sim/core/error.hpp"

#include <nlohmann/json.hpp>

#include <string>

namespace amsim::net {

class HttpError : public Error {
 public:
  HttpError(int status, std::string code, const std::string& message, std::string path = "")
      : Error(ErrorKind::kInvalidInput, std::move(code), message, std::move(path)), status_(status) {}
  int status() const { return status_; }

 private:
  int status_;
};

// The HTTP status an error maps to: an HttpError's own, else its kind's (400, 404, 409, 429).
int httpStatus(const Error& e);

// {"error": {"code", "message", "path"}}
nlohmann::json errorJson(const std::string& code, const std::string& message, const std::string& path);
inline nlohmann::json errorJson(const Error& e) { return errorJson(e.code(), e.what(), e.path()); }

// What a front end answers for a failed request: the status and {"error": {...}}.
struct ErrorReply {
  int status;
  nlohmann::json body;
};

// The reply for the exception being handled; call it only inside a catch block. The one
// exception -> reply rule of every front end (HTTP, /api/ws, the controller socket):
// amsim::Error by httpStatus(), a nlohmann::json::exception (a value of the wrong JSON type
// that no reader checked) 400 `invalid_type`, anything else 500 `internal_error`.
ErrorReply errorReplyForCurrentException();

// {"type": "error", "status", "error": {"code", "message", "path"}}: every WebSocket error
// frame (the stream's, /api/ws's, the controller socket's), to which a protocol may add
// what names the request ("id" on /api/ws, "session" for a binary command).
nlohmann::json errorFrame(ErrorReply reply);
// The frame for the exception being handled (errorReplyForCurrentException).
inline nlohmann::json errorFrameForCurrentException() { return errorFrame(errorReplyForCurrentException()); }

}  // namespace amsim::net
