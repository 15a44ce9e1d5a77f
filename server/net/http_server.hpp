// The network front: a TCP listener, HTTP sessions (keep-alive, size limits, read
// timeouts) and WebSocket sessions for /api/sessions/{id}/stream, /api/ws and /foxglove, on a small
// pool of I/O threads separate from the simulation workers (and the HTTP request handlers on
// a pool of their own). Beast lives only in
// the front's own files (http_server.cpp, http_session, ws_session, wake_queue,
// shared_state, beast_names); this header is Beast-free.
#pragma once

#include "server/engine/session_manager.hpp"
#include "server/net/router.hpp"

#include <chrono>
#include <cstddef>
#include <memory>
#include <string>

namespace amsim::net {

struct ServerConfig {
  std::string host = "127.0.0.1";
  unsigned short port = 8080;  // 0 = any free port (see HttpServer::port())
  int io_threads = 2;
  std::size_t max_body = 1 << 20;         // bytes of an HTTP request body
  std::size_t max_ws_message = 1 << 20;   // bytes of one WebSocket message
  std::chrono::milliseconds read_timeout{30000};   // an HTTP request must arrive within this
  std::chrono::milliseconds stall_timeout{10000};  // a WebSocket write may hang this long
  std::size_t client_queue = 256;         // telemetry frames queued per WebSocket client
  // A second listener that serves only the Foxglove WebSocket (any path, typically
  // ws://HOST:8765/?session=ID), with the same token and Origin rules.
  bool foxglove_listen = false;
  std::string foxglove_host = "127.0.0.1";
  unsigned short foxglove_port = 8765;  // 0 = any free port (see HttpServer::foxglovePort())
  // Opt-in: the I/O threads run under SCHED_FIFO at this priority (0 = the normal policy);
  // server/sys/realtime_scheduling.hpp says why and what it costs.
  int fifo_priority = 0;
};

class HttpServer {
 public:
  HttpServer(const ServerConfig& config, Router& router, engine::SessionManager& sessions);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds and starts the I/O threads; throws std::runtime_error when it cannot bind.
  void start();
  unsigned short port() const;
  unsigned short foxglovePort() const;  // 0 without foxglove_listen
  // Closes the listener and every connection (WebSockets get a close frame), then joins
  // the I/O threads.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace amsim::net
