// The client end of the controller socket (GET /api/sessions/{id}/control): a blocking
// WebSocket connection for out-of-process controllers such as `amsim controller`.
#pragma once

#include <memory>
#include <optional>
#include <string>

namespace amsim::net {

class ControllerClient {
 public:
  // Connects to `server` (http://host:port or ws://host:port) for session `session`;
  // throws std::runtime_error saying what failed.
  ControllerClient(const std::string& server, const std::string& session, const std::string& token = "");
  ~ControllerClient();
  ControllerClient(const ControllerClient&) = delete;
  ControllerClient& operator=(const ControllerClient&) = delete;

  // The next text message; nullopt once the server closed the connection.
  std::optional<std::string> read();
  void write(const std::string& text);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace amsim::net
