// A client-supplied value was rejected. `path` is the dotted JSON path of the field
// ("controller.gains.k", "model.links.1.length"; "" for the whole document) and `code` a
// stable machine-readable reason, so HTTP, WebSocket and CLI all report the same thing.
#pragma once

#include <stdexcept>
#include <string>

namespace amsim::io {

class FieldError : public std::runtime_error {
 public:
  FieldError(std::string path, const std::string& message, std::string code = "invalid_field")
      : std::runtime_error(message), path_(std::move(path)), code_(std::move(code)) {}
  const std::string& path() const { return path_; }
  const std::string& code() const { return code_; }

 private:
  std::string path_;
  std::string code_;
};

}  // namespace amsim::io
