// What one WebSocket connection speaks, without the socket: the telemetry stream
// (StreamProtocol), the /api/ws control socket (ControlProtocol), the external controller's
// socket (ControllerProtocol) and Foxglove (FoxgloveProtocol). The connection
// (net/ws_session, Beast) owns one, calls these hooks on its I/O thread (never two at once),
// and writes out what the protocol pushes into the connection's ClientChannel.
#pragma once

#include "server/engine/client_channel.hpp"

#include <cstddef>
#include <string_view>

namespace amsim::net {

// What the socket writes for one frame of the channel.
struct WsWrite {
  engine::Frame frame;
  bool binary = false;
  // When set, the frame's first `header_size` bytes are written from here instead (the
  // protocol's own buffer, valid until the next outgoing() call): Foxglove puts its client's
  // subscription id in a message shared by every client.
  const char* header = nullptr;
  std::size_t header_size = 0;
};

class WsProtocol {
 public:
  virtual ~WsProtocol() = default;

  // The handshake is done: subscribe, attach, greet.
  virtual void onOpen() = 0;
  // One whole message from the client. Never throw for anything the client sends (a
  // protocol answers bad input through its channel).
  virtual void onText(std::string_view message) = 0;
  virtual void onBinary(std::string_view message) = 0;
  // Every 250 ms while the connection is open.
  virtual void onTick() {}
  // The connection is gone (it is destroyed next); nothing it pushes is written any more.
  virtual void onClose() {}
  // True when the connection should close (policy_error) once its channel is written out:
  // a refused controller, after the error frame that says why.
  virtual bool closeWhenFlushed() const { return false; }
  // The outgoing channel hook: what the socket writes for `frame`, popped from the channel;
  // false to skip it (the next one is popped). By default the frame as it was pushed.
  virtual bool outgoing(engine::OutgoingFrame&& frame, WsWrite& write) {
    write.frame = std::move(frame.frame);
    write.binary = frame.binary;
    return true;
  }
};

}  // namespace amsim::net
