// The client end of the controller socket (GET /api/sessions/{id}/control): a blocking
// WebSocket connection for out-of-process controllers such as `amsim controller`.
#pragma once

#include <cstddef>
#include <memory>
#include <optional>
#include <string>

namespace amsim::net {

class ControllerClient {
 public:
  // Connects to `server` (http://host:port or ws://host:port) for session `session`, with
  // `query` (e.g. "encoding=binary&fields=xi,M0"; empty: none) on the socket's target;
  // throws std::runtime_error saying what failed (with the server's answer when it refused).
  ControllerClient(const std::string& server, const std::string& session, const std::string& token = "",
                   const std::string& query = "");
  ~ControllerClient();
  ControllerClient(const ControllerClient&) = delete;
  ControllerClient& operator=(const ControllerClient&) = delete;

  struct Message {
    std::string data;
    bool binary = false;  // a binary frame (a binary control request), else JSON text
  };
  // The next message; nullopt once the server closed the connection.
  std::optional<Message> read();
  void write(const std::string& text);
  void writeBinary(const char* data, std::size_t size);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace amsim::net
