// The outbound queue of one WebSocket client. Sessions' workers push serialized frames
// (shared, serialized once per sample for all clients); the client's socket pops them one
// write at a time. Telemetry is bounded: when the queue is full the oldest telemetry frame
// is dropped for this client only and counted, and the client is told its running loss
// count before its next frame. Events and replies are never dropped. Pushing never blocks
// on the network. A frame is text (JSON) unless pushed as binary (a binary control request),
// and the socket writes it with that opcode.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

namespace amsim::engine {

using Frame = std::shared_ptr<const std::string>;

// A frame as the socket's writer takes it: the bytes and whether they go as a binary
// WebSocket frame (else text).
struct OutgoingFrame {
  Frame frame;
  bool binary = false;
};

// Server-wide counters that every channel adds to (for GET /api/stats).
struct TelemetryCounters {
  std::atomic<std::uint64_t> frames_sent{0};
  std::atomic<std::uint64_t> frames_dropped{0};
  std::atomic<std::uint64_t> events_sent{0};
  std::atomic<std::int64_t> clients{0};
};

class ClientChannel {
 public:
  // `wake` is called (from the pushing thread, without locks held) when a frame arrives
  // while the writer is idle; it must only schedule the writer, never write inline.
  ClientChannel(std::size_t max_queued_telemetry, TelemetryCounters& counters,
                std::function<void()> wake);
  ~ClientChannel();
  ClientChannel(const ClientChannel&) = delete;
  ClientChannel& operator=(const ClientChannel&) = delete;

  void pushTelemetry(Frame frame, bool binary = false);
  void pushEvent(Frame frame, bool binary = false);

  // The next message to write (a {"type": "lost"} notice first when frames were dropped
  // since the last one); nullopt when empty, after which the next push wakes the writer.
  std::optional<OutgoingFrame> pop();

  // Stops accepting frames (the socket is gone); sessions then forget this channel.
  void close();
  bool closed() const { return closed_.load(std::memory_order_relaxed); }

  std::uint64_t lost() const;
  std::uint64_t id() const { return id_; }

 private:
  struct Item {
    Frame frame;
    bool telemetry;
    bool binary;
  };
  void push(Frame frame, bool telemetry, bool binary);

  const std::uint64_t id_;
  const std::size_t max_telemetry_;
  TelemetryCounters& counters_;
  std::function<void()> wake_;
  mutable std::mutex mutex_;
  std::deque<Item> queue_;
  std::size_t telemetry_queued_ = 0;
  std::uint64_t lost_ = 0;
  std::uint64_t lost_reported_ = 0;
  bool writer_idle_ = true;
  std::atomic<bool> closed_{false};
};

}  // namespace amsim::engine
