// The one error shape that crosses the layers. The model, the laws, the scenario reader
// and the engine all throw it; only the front ends (server/net/, server/cli/) turn it into
// an HTTP status, a WebSocket error message or a CLI exit code.
//
// `path` is the dotted JSON path of the value at fault ("controller.gains.k",
// "model.links.1.length"; "" for a whole document) and `code` a stable machine-readable
// reason ("invalid_field", "out_of_range", ...), so every front end reports the same thing.
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace amsim {

// What went wrong, as the caller must react to it; front ends map each to their own terms
// (HTTP: 400, 404, 409, 429, 503).
enum class ErrorKind {
  kInvalidInput,   // a supplied value is malformed or breaks a rule
  kNotFound,       // the named thing does not exist
  kConflict,       // it exists, but its state forbids the request (ended, archived, paused)
  kLimitReached,   // a configured capacity is full
  kUnavailable,    // a resource it needs could not be set up (a DDS entity, a file system)
};

class Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, std::string code, const std::string& message, std::string path = "")
      : std::runtime_error(message), kind_(kind), code_(std::move(code)), path_(std::move(path)) {}

  ErrorKind kind() const { return kind_; }
  const std::string& code() const { return code_; }
  const std::string& path() const { return path_; }

  // The same error seen from a document that holds the failing value under `prefix`:
  // a gain error at "k" becomes "controller.gains.k". The message is kept as it is.
  Error under(std::string_view prefix) const {
    if (prefix.empty()) return *this;
    std::string rooted(prefix);
    if (!path_.empty()) rooted += "." + path_;
    return Error(kind_, code_, what(), std::move(rooted));
  }

 private:
  ErrorKind kind_;
  std::string code_;
  std::string path_;
};

// A supplied value at `path` was rejected: the common case.
inline Error fieldError(std::string path, const std::string& message,
                        std::string code = "invalid_field") {
  return Error(ErrorKind::kInvalidInput, std::move(code), message, std::move(path));
}

// A supplied value breaks a rule of its field (a range, a relation to another field).
inline Error rangeError(std::string path, const std::string& message) {
  return fieldError(std::move(path), message, "out_of_range");
}

}  // namespace amsim
