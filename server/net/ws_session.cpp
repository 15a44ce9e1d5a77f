#include "server/net/ws_session.hpp"

#include "amsim/version.hpp"
#include "server/io/json_text.hpp"
#include "server/net/api_error.hpp"
#include "server/net/ws_protocol_factory.hpp"

#include <boost/asio/post.hpp>

#include <array>
#include <string_view>

namespace amsim::net {

WsSession::WsSession(tcp::socket&& socket, std::shared_ptr<SharedState> shared, WsTarget target, WakeQueue& wakes)
    : ws_(std::move(socket)), shared_(std::move(shared)), target_(std::move(target)), wakes_(wakes),
      stall_timer_(ws_.get_executor()) {}

WsSession::~WsSession() {
  if (channel_) channel_->close();
  std::lock_guard lock(shared_->mutex);
  shared_->websockets.erase(this);
}

void WsSession::run(http::request<http::string_body> req) {
  {
    std::lock_guard lock(shared_->mutex);
    shared_->websockets[this] = weak_from_this();
  }
  websocket::stream_base::timeout timeouts{};
  timeouts.handshake_timeout = std::chrono::seconds(10);
  timeouts.idle_timeout = shared_->config.stall_timeout;
  timeouts.keep_alive_pings = true;
  ws_.set_option(timeouts);
  ws_.set_option(websocket::stream_base::decorator([subprotocol = target_.subprotocol](websocket::response_type& res) {
    res.set(http::field::server, kServerName);
    if (!subprotocol.empty()) res.set(http::field::sec_websocket_protocol, subprotocol);
  }));
  ws_.read_message_max(shared_->config.max_ws_message);
  ws_.async_accept(req, beast::bind_front_handler(&WsSession::onAccept, shared_from_this()));
}

void WsSession::close() {
  asio::post(ws_.get_executor(), [self = shared_from_this()] {
    if (self->closed_) return;
    if (!self->writing_) {
      self->ws_.async_close(websocket::close_code::going_away, [self](beast::error_code) { self->cleanup(); });
    } else {
      beast::error_code ec;
      beast::get_lowest_layer(self->ws_).close(ec);
    }
  });
}

void WsSession::onAccept(beast::error_code ec) {
  if (ec) return cleanup();
  std::weak_ptr<WsSession> weak = weak_from_this();
  channel_ = std::make_shared<engine::ClientChannel>(wsQueueFrames(target_, shared_->config.client_queue),
                                                     shared_->sessions.telemetry(),
                                                     [weak, &wakes = wakes_] { wakes.wake(weak); });
  protocol_ = makeWsProtocol(target_, shared_->sessions, shared_->foxglove_channels, channel_);
  protocol_->onOpen();
  armStallTimer();
  doRead();
}

void WsSession::doRead() {
  ws_.async_read(buffer_, beast::bind_front_handler(&WsSession::onRead, shared_from_this()));
}

void WsSession::onRead(beast::error_code ec, std::size_t) {
  if (ec) return cleanup();
  // The message in place (a flat_buffer is one contiguous block): the controller's
  // commands are read without copying them out.
  const auto data = buffer_.cdata();
  const std::string_view message(static_cast<const char*>(data.data()), data.size());
  // After cleanup (a failed write, the stall check) the socket may still deliver a message:
  // there is no protocol left to read it.
  if (protocol_) {
    try {
      if (ws_.got_binary()) protocol_->onBinary(message);
      else protocol_->onText(message);
    } catch (...) {  // the protocols answer bad input themselves; never let a message take the thread down
      channel_->pushEvent(std::make_shared<const std::string>(io::toText(errorFrameForCurrentException())));
    }
  }
  buffer_.consume(buffer_.size());
  doRead();
}

void WsSession::writeNext() {
  if (writing_ || closed_ || closing_ || !channel_) return;
  for (;;) {
    auto popped = channel_->pop();
    if (!popped) {
      if (protocol_->closeWhenFlushed() && !closing_) {
        closing_ = true;
        ws_.async_close(websocket::close_code::policy_error,
                        [self = shared_from_this()](beast::error_code) { self->cleanup(); });
      }
      return;
    }
    write_started_ = std::chrono::steady_clock::now();
    WsWrite write;
    if (!protocol_->outgoing(std::move(*popped), write)) continue;
    writing_ = std::move(write.frame);
    ws_.binary(write.binary);  // binary control requests and Foxglove messages; everything else is JSON text
    if (write.header) {
      const std::array<asio::const_buffer, 2> buffers{
          asio::buffer(write.header, write.header_size),
          asio::buffer(writing_->data() + write.header_size, writing_->size() - write.header_size)};
      ws_.async_write(buffers, beast::bind_front_handler(&WsSession::onWrite, shared_from_this()));
    } else {
      ws_.async_write(asio::buffer(*writing_), beast::bind_front_handler(&WsSession::onWrite, shared_from_this()));
    }
    return;
  }
}

void WsSession::onWrite(beast::error_code ec, std::size_t) {
  writing_.reset();
  if (ec) return cleanup();
  writeNext();
}

// A client whose socket accepts nothing for stall_timeout is disconnected; until then
// its queue drops old telemetry (ClientChannel) so nothing upstream waits.
void WsSession::armStallTimer() {
  stall_timer_.expires_after(std::chrono::milliseconds(250));
  stall_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
    if (ec || self->closed_) return;
    if (self->writing_ &&
        std::chrono::steady_clock::now() - self->write_started_ > self->shared_->config.stall_timeout) {
      beast::error_code ignored;
      beast::get_lowest_layer(self->ws_).close(ignored);
      self->cleanup();
      return;
    }
    self->protocol_->onTick();
    self->armStallTimer();
  });
}

void WsSession::cleanup() {
  if (closed_) return;
  closed_ = true;
  stall_timer_.cancel();
  if (channel_) channel_->close();
  if (protocol_) protocol_->onClose();
  protocol_.reset();
}

}  // namespace amsim::net
