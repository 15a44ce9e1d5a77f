// One WebSocket connection (Beast): the handshake, the read loop, the writer that drains the
// connection's engine::ClientChannel (one frame in flight; wakes batched per I/O thread by
// its WakeQueue), the stall check, and close. What it speaks is its WsProtocol (stream,
// /api/ws, controller, Foxglove: ws_protocol_factory), which reads the client's messages
// and pushes what it sends into the channel. Internal to the Beast front.
#pragma once

#include "server/engine/client_channel.hpp"
#include "server/net/beast_names.hpp"
#include "server/net/router.hpp"
#include "server/net/shared_state.hpp"
#include "server/net/wake_queue.hpp"
#include "server/net/ws_protocol.hpp"

#include <boost/asio/steady_timer.hpp>

#include <chrono>
#include <memory>

namespace amsim::net {

class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  // `wakes`: the queue of the I/O thread that runs `socket`'s executor.
  WsSession(tcp::socket&& socket, std::shared_ptr<SharedState> shared, WsTarget target,
            WakeQueue& wakes);
  ~WsSession();

  // Called by WakeQueue::drain on this connection's thread: its channel has frames.
  void onWake() { writeNext(); }

  void run(http::request<http::string_body> req);

  // Called by shutdown from any thread.
  void close();

 private:
  void onAccept(beast::error_code ec);
  void doRead();
  void onRead(beast::error_code ec, std::size_t);
  void writeNext();
  void onWrite(beast::error_code ec, std::size_t);
  void armStallTimer();
  void cleanup();

  // On the bare socket, not beast::tcp_stream: the WebSocket stream keeps its own timeouts
  // (handshake, idle pings), and tcp_stream's per-operation timer and rate-policy
  // bookkeeping would be paid on every telemetry frame of every client.
  websocket::stream<tcp::socket> ws_;
  beast::flat_buffer buffer_;
  std::shared_ptr<SharedState> shared_;
  WsTarget target_;
  WakeQueue& wakes_;  // outlives every connection: the I/O threads are joined first
  std::shared_ptr<engine::ClientChannel> channel_;
  std::unique_ptr<WsProtocol> protocol_;  // from the handshake until cleanup
  bool closing_ = false;
  engine::Frame writing_;
  std::chrono::steady_clock::time_point write_started_;
  asio::steady_timer stall_timer_;
  bool closed_ = false;
};

}  // namespace amsim::net
