#include "server/engine/client_channel.hpp"

#include <utility>

namespace amsim::engine {

namespace {
std::atomic<std::uint64_t> next_channel_id{1};
}

ClientChannel::ClientChannel(std::size_t max_queued_telemetry, TelemetryCounters& counters,
                             std::function<void()> wake)
    : id_(next_channel_id.fetch_add(1)),
      max_telemetry_(max_queued_telemetry == 0 ? 1 : max_queued_telemetry),
      counters_(counters),
      wake_(std::move(wake)) {
  counters_.clients.fetch_add(1);
}

ClientChannel::~ClientChannel() { counters_.clients.fetch_sub(1); }

void ClientChannel::pushTelemetry(Frame frame, bool binary) { push(std::move(frame), true, binary); }
void ClientChannel::pushEvent(Frame frame, bool binary) { push(std::move(frame), false, binary); }

void ClientChannel::push(Frame frame, bool telemetry, bool binary) {
  if (closed()) return;
  bool wake = false;
  {
    std::lock_guard lock(mutex_);
    if (telemetry && telemetry_queued_ >= max_telemetry_) {
      // Drop the oldest telemetry frame; events keep their place.
      for (auto it = queue_.begin(); it != queue_.end(); ++it) {
        if (it->telemetry) {
          queue_.erase(it);
          --telemetry_queued_;
          ++lost_;
          counters_.frames_dropped.fetch_add(1, std::memory_order_relaxed);
          break;
        }
      }
    }
    queue_.push_back({std::move(frame), telemetry, binary});
    if (telemetry) ++telemetry_queued_;
    if (writer_idle_) {
      writer_idle_ = false;
      wake = true;
    }
  }
  if (wake && wake_) wake_();
}

std::optional<OutgoingFrame> ClientChannel::pop() {
  std::lock_guard lock(mutex_);
  if (lost_ != lost_reported_) {
    lost_reported_ = lost_;
    return OutgoingFrame{std::make_shared<const std::string>(
        "{\"type\":\"lost\",\"lost\":" + std::to_string(lost_) + "}")};
  }
  if (queue_.empty()) {
    writer_idle_ = true;
    return std::nullopt;
  }
  Item item = std::move(queue_.front());
  queue_.pop_front();
  if (item.telemetry) {
    --telemetry_queued_;
    counters_.frames_sent.fetch_add(1, std::memory_order_relaxed);
  } else {
    counters_.events_sent.fetch_add(1, std::memory_order_relaxed);
  }
  return OutgoingFrame{std::move(item.frame), item.binary};
}

void ClientChannel::close() {
  closed_.store(true);
  std::lock_guard lock(mutex_);
  queue_.clear();
  telemetry_queued_ = 0;
}

std::uint64_t ClientChannel::lost() const {
  std::lock_guard lock(mutex_);
  return lost_;
}

}  // namespace amsim::engine
