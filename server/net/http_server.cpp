// Follows the shape of Beast's advanced server example (listener, HTTP session, WebSocket
// session, shared state; connections kept alive by their handlers), with the unbounded send
// queue replaced by engine::ClientChannel. Each I/O thread runs its own io_context and a
// connection lives on one of them, so a connection's handlers are serialized without a
// strand. Telemetry fan-out is the hot path (one session, a thousand clients, 60 frames a
// second each): a session's worker hands a frame to every client's channel, and the wake
// of each idle client is batched per I/O thread (WakeQueue) so that one post to the thread
// starts the writes of every client that became ready in that burst. The API's request
// handlers run on a separate pool, so a long request never stalls a thread's telemetry.
#include "server/net/http_server.hpp"

#include "server/sys/realtime_scheduling.hpp"
#include "server/sys/thread_name.hpp"
#include "server/sys/wake_batch.hpp"

#include "amsim/version.hpp"
#include "server/io/json_text.hpp"
#include "server/net/api_error.hpp"
#include "server/net/control_protocol.hpp"
#include "server/net/foxglove_protocol.hpp"
#include "server/net/controller_protocol.hpp"

#include <boost/asio/dispatch.hpp>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/thread_pool.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <algorithm>
#include <array>
#include <map>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>
#include <vector>

namespace amsim::net {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace asio = boost::asio;
using tcp = asio::ip::tcp;

namespace {

class WsSession;

// The WebSocket clients of one I/O thread whose channels got a frame while their writer was
// idle. The first wake of a burst posts one drain to the thread; the rest only join the
// list, so a frame fanned out to a thousand clients costs a few posts rather than a
// thousand (each a handler allocation on the session's thread plus a scheduler lock).
// Wakes come from any thread (session workers, other I/O threads); drain() runs on this
// queue's thread, where its clients' handlers run, so it may start their writes directly.
class WakeQueue {
 public:
  explicit WakeQueue(asio::io_context& ioc) : ioc_(ioc) {}

  void wake(std::weak_ptr<WsSession> session) {
    {
      std::lock_guard lock(mutex_);
      ready_.push_back(std::move(session));
      if (drain_posted_) return;
      drain_posted_ = true;
    }
    // A worker advancing the sessions due at a tick holds the wake until it has pushed
    // them all (sys::WakeBatch): the thread then wakes once for the whole tick.
    if (sys::WakeBatch::hold(this, &WakeQueue::postDrain)) return;
    postDrain(this);
  }

 private:
  static void postDrain(void* queue) {
    auto* self = static_cast<WakeQueue*>(queue);
    asio::post(self->ioc_, [self] { self->drain(); });
  }
  void drain();

  asio::io_context& ioc_;
  std::mutex mutex_;
  std::vector<std::weak_ptr<WsSession>> ready_;
  bool drain_posted_ = false;
  std::vector<std::weak_ptr<WsSession>> draining_;  // only touched by drain(); keeps its capacity
};

// One I/O thread's event loop and its wake queue.
struct IoThread {
  IoThread() : ioc(1), work(ioc.get_executor()), wakes(ioc) {}
  asio::io_context ioc;
  asio::executor_work_guard<asio::io_context::executor_type> work;  // run() waits for connections
  WakeQueue wakes;
  std::thread thread;
};

// What every connection shares: configuration, the API, and the live WebSocket sessions
// (so shutdown can close them).
struct Shared {
  Shared(const ServerConfig& c, Router& r, engine::SessionManager& s) : config(c), router(r), sessions(s) {}
  const ServerConfig config;
  Router& router;
  engine::SessionManager& sessions;
  foxglove::ChannelRegistry foxglove_channels;
  std::mutex mutex;
  std::map<const WsSession*, std::weak_ptr<WsSession>> websockets;
  bool stopping = false;
  asio::thread_pool* handlers = nullptr;  // runs the API's request handlers (HttpServer::Impl owns it)
};

HttpRequest toPlain(const http::request<http::string_body>& req) {
  HttpRequest plain;
  plain.method = std::string(req.method_string());
  plain.target = std::string(req.target());
  for (const auto& field : req) {
    std::string name(field.name_string());
    std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::tolower(c); });
    plain.headers[name] = std::string(field.value());
  }
  plain.body = req.body();
  return plain;
}

http::response<http::string_body> toBeast(const HttpResponse& r, unsigned version, bool keep_alive, bool head) {
  http::response<http::string_body> res{static_cast<http::status>(r.status), version};
  res.set(http::field::server, kServerName);
  if (!r.content_type.empty()) res.set(http::field::content_type, r.content_type);
  for (const auto& [name, value] : r.headers) res.set(name, value);
  res.keep_alive(keep_alive);
  if (head) {
    res.content_length(r.body.size());
  } else {
    res.body() = r.body;
    res.prepare_payload();
  }
  return res;
}

// ---------------------------------------------------------------------------------------
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  // `wakes`: the queue of the I/O thread that runs `socket`'s executor.
  WsSession(tcp::socket&& socket, std::shared_ptr<Shared> shared, WsTarget target, WakeQueue& wakes)
      : ws_(std::move(socket)), shared_(std::move(shared)), target_(std::move(target)), wakes_(wakes),
        stall_timer_(ws_.get_executor()) {}

  // Called by WakeQueue::drain on this connection's thread: its channel has frames.
  void onWake() { writeNext(); }

  ~WsSession() {
    if (channel_) channel_->close();
    std::lock_guard lock(shared_->mutex);
    shared_->websockets.erase(this);
  }

  void run(http::request<http::string_body> req) {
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

  // Called by shutdown from any thread.
  void close() {
    asio::post(ws_.get_executor(), [self = shared_from_this()] {
      if (self->closed_) return;
      if (!self->writing_) {
        self->ws_.async_close(websocket::close_code::going_away,
                              [self](beast::error_code) { self->cleanup(); });
      } else {
        beast::error_code ec;
        beast::get_lowest_layer(self->ws_).close(ec);
      }
    });
  }

 private:
  void onAccept(beast::error_code ec) {
    if (ec) return cleanup();
    std::weak_ptr<WsSession> weak = weak_from_this();
    // --client-queue counts samples: a Foxglove client gets up to four messages per sample
    // (Time, state, control, tf), so its queue holds as many samples as a stream client's.
    const std::size_t queue = shared_->config.client_queue *
                              (target_.kind == WsTarget::Kind::kFoxglove ? foxglove::kMessagesPerSample : 1);
    channel_ = std::make_shared<engine::ClientChannel>(queue, shared_->sessions.telemetry(),
                                                       [weak, &wakes = wakes_] { wakes.wake(weak); });
    if (target_.kind == WsTarget::Kind::kControl) {
      control_ = std::make_unique<ControlProtocol>(shared_->sessions, channel_);
    } else if (target_.kind == WsTarget::Kind::kFoxglove) {
      foxglove_ = std::make_unique<FoxgloveProtocol>(shared_->foxglove_channels, shared_->sessions, channel_,
                                                     target_.session, target_.hz);
      foxglove_->start();
    } else if (target_.kind == WsTarget::Kind::kController) {
      std::optional<std::string> refused;
      try {
        controller_ = std::make_unique<ControllerProtocol>(shared_->sessions.get(target_.session), channel_,
                                                           target_.controller_format);
        refused = controller_->attach();
      } catch (const Error& e) {
        nlohmann::json err = errorJson(e);
        err["type"] = "error";
        err["status"] = httpStatus(e);
        refused = io::toText(err);
      }
      if (refused) {
        // Say why, then close once it is written.
        controller_.reset();
        close_when_flushed_ = true;
        channel_->pushEvent(std::make_shared<const std::string>(std::move(*refused)));
      }
    } else {
      try {
        session_ = shared_->sessions.get(target_.session);
        session_->subscribe(channel_, target_.hz);
      } catch (const Error& e) {
        nlohmann::json err = errorJson(e);
        err["type"] = "error";
        channel_->pushEvent(std::make_shared<const std::string>(io::toText(err)));
      }
    }
    armStallTimer();
    doRead();
  }

  void doRead() {
    ws_.async_read(buffer_, beast::bind_front_handler(&WsSession::onRead, shared_from_this()));
  }

  void onRead(beast::error_code ec, std::size_t) {
    if (ec) {
      if (ec == websocket::error::message_too_big && channel_) {
        // Say why before the socket goes (Beast has already sent a close frame).
      }
      return cleanup();
    }
    // The message in place (a flat_buffer is one contiguous block): the controller's
    // commands are read without copying them out.
    const auto data = buffer_.cdata();
    const std::string_view message(static_cast<const char*>(data.data()), data.size());
    if (control_) {
      std::optional<std::string> reply;
      try {
        reply = ws_.got_binary() ? control_->handleBinary(message) : control_->handle(message);
      } catch (const std::exception& e) {
        reply = io::toText(errorJson("internal_error", e.what(), ""));
      }
      if (reply) channel_->pushEvent(std::make_shared<const std::string>(std::move(*reply)));
    } else if (controller_) {
      if (auto reply = ws_.got_binary() ? controller_->handleBinary(message) : controller_->handle(message))
        channel_->pushEvent(std::make_shared<const std::string>(std::move(*reply)));
    }
    if (foxglove_) {
      if (ws_.got_text()) {
        foxglove_->handle(message);
      } else {
        channel_->pushEvent(std::make_shared<const std::string>(
            FoxgloveProtocol::statusMessage(2, "this server does not offer clientPublish: binary messages are ignored")));
      }
    }
    buffer_.consume(buffer_.size());
    doRead();
  }

  void writeNext() {
    if (writing_ || closed_ || closing_ || !channel_) return;
    if (foxglove_) return writeNextFoxglove();
    auto frame = channel_->pop();
    if (!frame) {
      if (close_when_flushed_ && !closing_) {
        closing_ = true;
        ws_.async_close(websocket::close_code::policy_error,
                        [self = shared_from_this()](beast::error_code) { self->cleanup(); });
      }
      return;
    }
    writing_ = std::move(frame->frame);
    write_started_ = std::chrono::steady_clock::now();
    ws_.binary(frame->binary);  // binary control requests; everything else is JSON text
    ws_.async_write(asio::buffer(*writing_),
                    beast::bind_front_handler(&WsSession::onWrite, shared_from_this()));
  }

  // Foxglove frames carry the server's channel id: write them with this client's
  // subscription id (skipping channels it has left), the payload shared, not copied.
  void writeNextFoxglove() {
    for (;;) {
      auto popped = channel_->pop();
      if (!popped) return;
      // Foxglove frames say their opcode themselves (the protocol's first byte).
      engine::Frame frame = std::move(popped->frame);
      const std::string& f = *frame;
      write_started_ = std::chrono::steady_clock::now();
      if (!f.empty() && static_cast<unsigned char>(f[0]) == foxglove::kMessageData && f.size() >= foxglove::kMessageHeader) {
        std::uint32_t channel = 0;
        for (int i = 0; i < 4; ++i) channel |= static_cast<std::uint32_t>(static_cast<unsigned char>(f[1 + i])) << (8 * i);
        const auto subscription = foxglove_->subscriptionOf(channel);
        if (!subscription) continue;
        std::copy(f.begin(), f.begin() + foxglove::kMessageHeader, header_.begin());
        for (int i = 0; i < 4; ++i) header_[1 + i] = static_cast<char>((*subscription >> (8 * i)) & 0xff);
        writing_ = std::move(frame);
        const std::array<asio::const_buffer, 2> buffers{
            asio::buffer(header_), asio::buffer(writing_->data() + foxglove::kMessageHeader,
                                                writing_->size() - foxglove::kMessageHeader)};
        ws_.binary(true);
        ws_.async_write(buffers, beast::bind_front_handler(&WsSession::onWrite, shared_from_this()));
        return;
      }
      if (!f.empty() && static_cast<unsigned char>(f[0]) == foxglove::kTime) {
        writing_ = std::move(frame);
        ws_.binary(true);
      } else if (f.rfind("{\"type\":\"lost\"", 0) == 0) {
        // ClientChannel's loss notice, in this protocol's words.
        const std::uint64_t lost = channel_->lost();
        writing_ = std::make_shared<const std::string>(FoxgloveProtocol::statusMessage(
            1, "Send buffer limit reached: " + std::to_string(lost) + " telemetry messages dropped so far",
            "amsim-send-buffer"));
        ws_.text(true);
      } else {
        writing_ = std::move(frame);
        ws_.text(true);
      }
      ws_.async_write(asio::buffer(*writing_), beast::bind_front_handler(&WsSession::onWrite, shared_from_this()));
      return;
    }
  }

  void onWrite(beast::error_code ec, std::size_t) {
    writing_.reset();
    if (ec) return cleanup();
    writeNext();
  }

  // A client whose socket accepts nothing for stall_timeout is disconnected; until then
  // its queue drops old telemetry (ClientChannel) so nothing upstream waits.
  void armStallTimer() {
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
      if (self->foxglove_) self->foxglove_->refresh();
      self->armStallTimer();
    });
  }

  void cleanup() {
    if (closed_) return;
    closed_ = true;
    stall_timer_.cancel();
    if (channel_) channel_->close();
    if (session_) session_->unsubscribe(channel_->id());
    control_.reset();
    foxglove_.reset();
    controller_.reset();
    session_.reset();
  }

  // On the bare socket, not beast::tcp_stream: the WebSocket stream keeps its own timeouts
  // (handshake, idle pings), and tcp_stream's per-operation timer and rate-policy
  // bookkeeping would be paid on every telemetry frame of every client.
  websocket::stream<tcp::socket> ws_;
  beast::flat_buffer buffer_;
  std::shared_ptr<Shared> shared_;
  WsTarget target_;
  WakeQueue& wakes_;  // outlives every connection: the I/O threads are joined first
  std::shared_ptr<engine::ClientChannel> channel_;
  std::unique_ptr<ControlProtocol> control_;
  std::unique_ptr<FoxgloveProtocol> foxglove_;
  std::array<char, foxglove::kMessageHeader> header_{};
  std::unique_ptr<ControllerProtocol> controller_;  // on /api/sessions/{id}/control
  bool close_when_flushed_ = false;  // a refused controller: close after the error is written
  bool closing_ = false;
  std::shared_ptr<engine::Session> session_;
  engine::Frame writing_;
  std::chrono::steady_clock::time_point write_started_;
  asio::steady_timer stall_timer_;
  bool closed_ = false;
};

void WakeQueue::drain() {
  {
    std::lock_guard lock(mutex_);
    draining_.swap(ready_);
    drain_posted_ = false;
  }
  for (auto& weak : draining_)
    if (auto session = weak.lock()) session->onWake();
  draining_.clear();
}

// ---------------------------------------------------------------------------------------
class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  // `foxglove_only`: the --foxglove-listen port, where every upgrade is a Foxglove client.
  // `wakes`: the queue of the I/O thread that runs `socket`'s executor.
  HttpSession(tcp::socket&& socket, std::shared_ptr<Shared> shared, WakeQueue& wakes, bool foxglove_only)
      : stream_(std::move(socket)), shared_(std::move(shared)), wakes_(wakes), foxglove_only_(foxglove_only) {}

  void run() {
    asio::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::doRead, shared_from_this()));
  }

 private:
  void doRead() {
    parser_.emplace();
    parser_->header_limit(16 * 1024);
    parser_->body_limit(shared_->config.max_body);
    stream_.expires_after(shared_->config.read_timeout);
    http::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::onRead, shared_from_this()));
  }

  void onRead(beast::error_code ec, std::size_t) {
    if (ec == http::error::end_of_stream || ec == beast::error::timeout || ec == asio::error::operation_aborted)
      return doClose();
    if (ec == http::error::body_limit)
      return sendClosing(errorResponse(413, "body_too_large",
                                       "the request body exceeds " + std::to_string(shared_->config.max_body) + " bytes"));
    if (ec == http::error::header_limit)
      return sendClosing(errorResponse(431, "headers_too_large", "the request headers exceed 16 KiB"));
    if (ec && ec.category() == http::make_error_code(http::error::bad_target).category())
      return sendClosing(errorResponse(400, "bad_request", "malformed HTTP request: " + ec.message()));
    if (ec) return doClose();

    auto& req = parser_->get();
    if (foxglove_only_ && !websocket::is_upgrade(req))
      return sendClosing(errorResponse(404, "not_found",
                                       "this port serves only the Foxglove WebSocket (ws://host:port/?session=ID)", ""));
    if (websocket::is_upgrade(req)) {
      HttpRequest plain = toPlain(req);
      if (foxglove_only_) {
        // Any path is the Foxglove endpoint here; the query (session, hz, token) stays.
        const auto q = plain.target.find('?');
        plain.target = "/foxglove" + (q == std::string::npos ? std::string() : plain.target.substr(q));
      }
      auto resolved = shared_->router.resolveUpgrade(plain);
      if (auto* refused = std::get_if<HttpResponse>(&resolved)) return sendClosing(*refused);
      {
        std::lock_guard lock(shared_->mutex);
        if (shared_->stopping) return doClose();
      }
      std::make_shared<WsSession>(stream_.release_socket(), shared_, std::get<WsTarget>(resolved), wakes_)
          ->run(parser_->release());
      return;
    }
    // A request handler may take a while (an export, an archive query), and an I/O thread
    // also carries its share of every session's telemetry: handlers run on their own pool,
    // and the answer is written back on this connection's thread.
    asio::post(*shared_->handlers, [self = shared_from_this(), plain = toPlain(req), version = req.version(),
                                    keep_alive = req.keep_alive(), head = req.method() == http::verb::head] {
      HttpResponse r;
      try {
        r = self->shared_->router.handle(plain);
      } catch (const std::exception& e) {  // handle() answers everything; never let a request take a thread down
        r = errorResponse(500, "internal_error", e.what());
      }
      asio::post(self->stream_.get_executor(), [self, res = toBeast(r, version, keep_alive, head)]() mutable {
        self->send(std::move(res));
      });
    });
  }

  void send(http::response<http::string_body> res) {
    response_ = std::move(res);
    stream_.expires_after(shared_->config.read_timeout);
    http::async_write(stream_, response_,
                      beast::bind_front_handler(&HttpSession::onWrite, shared_from_this(), response_.need_eof()));
  }

  // Answers a request that could not be (fully) read, then closes; the rest of what the
  // client sends is drained first so it sees the answer instead of a reset connection.
  void sendClosing(const HttpResponse& r) {
    draining_ = true;
    send(toBeast(r, 11, false, false));
  }

  void onWrite(bool close, beast::error_code ec, std::size_t) {
    if (ec) return doClose();
    if (close || draining_) {
      beast::error_code ignored;
      stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
      if (draining_) return drain();
      return;
    }
    doRead();
  }

  void drain() {
    drain_buffer_.resize(64 * 1024);
    stream_.expires_after(std::chrono::seconds(2));
    stream_.async_read_some(asio::buffer(drain_buffer_),
                            [self = shared_from_this()](beast::error_code ec, std::size_t n) {
                              self->drained_ += n;
                              if (ec || self->drained_ > 64 * self->shared_->config.max_body) return self->doClose();
                              self->drain();
                            });
  }

  void doClose() {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
    stream_.socket().close(ignored);
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::shared_ptr<Shared> shared_;
  WakeQueue& wakes_;
  std::optional<http::request_parser<http::string_body>> parser_;
  http::response<http::string_body> response_;
  bool draining_ = false;
  const bool foxglove_only_;
  std::vector<char> drain_buffer_;
  std::size_t drained_ = 0;
};

}  // namespace

// ---------------------------------------------------------------------------------------
struct HttpServer::Impl {
  Impl(const ServerConfig& config, Router& router, engine::SessionManager& sessions)
      : shared(std::make_shared<Shared>(config, router, sessions)),
        io(makeIoThreads(std::max(1, config.io_threads))),
        handlers(static_cast<std::size_t>(std::max(1, config.io_threads))),
        acceptor(io.front()->ioc),
        foxglove_acceptor(io.front()->ioc) {
    shared->handlers = &handlers;
  }

  static std::vector<std::unique_ptr<IoThread>> makeIoThreads(int n) {
    std::vector<std::unique_ptr<IoThread>> threads;
    for (int i = 0; i < n; ++i) threads.push_back(std::make_unique<IoThread>());
    return threads;
  }

  // Connections are dealt to the I/O threads in turn (both acceptors run on the first
  // thread, so the counter needs no lock).
  void doAccept(tcp::acceptor& from, bool foxglove_only) {
    IoThread& to = *io[next_io++ % io.size()];
    from.async_accept(to.ioc, [this, &from, &to, foxglove_only](beast::error_code ec, tcp::socket socket) {
      if (ec) {
        if (ec == asio::error::operation_aborted || !from.is_open()) return;
      } else {
        beast::error_code ignored;
        socket.set_option(tcp::no_delay(true), ignored);
        std::make_shared<HttpSession>(std::move(socket), shared, to.wakes, foxglove_only)->run();
      }
      doAccept(from, foxglove_only);
    });
  }

  // Binds and listens; throws std::runtime_error naming the address when it cannot.
  static unsigned short listen(tcp::acceptor& acceptor, const std::string& host, unsigned short port) {
    beast::error_code ec;
    const auto address = asio::ip::make_address(host, ec);
    if (ec) throw std::runtime_error("invalid listen address '" + host + "': " + ec.message());
    const tcp::endpoint endpoint{address, port};
    acceptor.open(endpoint.protocol(), ec);
    if (!ec) acceptor.set_option(asio::socket_base::reuse_address(true), ec);
    if (!ec) acceptor.bind(endpoint, ec);
    if (!ec) acceptor.listen(asio::socket_base::max_listen_connections, ec);
    if (ec) throw std::runtime_error("cannot listen on " + host + ":" + std::to_string(port) + ": " + ec.message());
    return acceptor.local_endpoint().port();
  }

  std::shared_ptr<Shared> shared;
  std::vector<std::unique_ptr<IoThread>> io;
  // Declared after `io`: destroyed first, so the connections its pending jobs hold are
  // released while their event loops still exist.
  asio::thread_pool handlers;
  std::size_t next_io = 0;
  tcp::acceptor acceptor;
  tcp::acceptor foxglove_acceptor;
  unsigned short foxglove_port = 0;
  bool running = false;
  unsigned short port = 0;
};

HttpServer::HttpServer(const ServerConfig& config, Router& router, engine::SessionManager& sessions)
    : impl_(std::make_unique<Impl>(config, router, sessions)) {}

HttpServer::~HttpServer() { stop(); }

void HttpServer::start() {
  const ServerConfig& config = impl_->shared->config;
  impl_->port = Impl::listen(impl_->acceptor, config.host, config.port);
  if (config.foxglove_listen)
    impl_->foxglove_port = Impl::listen(impl_->foxglove_acceptor, config.foxglove_host, config.foxglove_port);
  impl_->doAccept(impl_->acceptor, false);
  if (config.foxglove_listen) impl_->doAccept(impl_->foxglove_acceptor, true);
  for (std::size_t i = 0; i < impl_->io.size(); ++i) {
    impl_->io[i]->thread = std::thread([&ioc = impl_->io[i]->ioc, i, priority = config.fifo_priority] {
      sys::nameCurrentThread("amsim-io-" + std::to_string(i));
      // serve checked that the system allows it before starting (fifoSchedulingRefusal).
      if (priority > 0) (void)sys::enterFifoScheduling(priority);
      ioc.run();
    });
  }
  impl_->running = true;
}

unsigned short HttpServer::port() const { return impl_->port; }
unsigned short HttpServer::foxglovePort() const { return impl_->foxglove_port; }

void HttpServer::stop() {
  if (!impl_->running) return;
  impl_->running = false;
  std::vector<std::shared_ptr<WsSession>> open;
  {
    std::lock_guard lock(impl_->shared->mutex);
    impl_->shared->stopping = true;
    for (auto& [ptr, weak] : impl_->shared->websockets)
      if (auto s = weak.lock()) open.push_back(std::move(s));
  }
  asio::post(impl_->acceptor.get_executor(), [this] {
    beast::error_code ignored;
    impl_->acceptor.close(ignored);
  });
  asio::post(impl_->foxglove_acceptor.get_executor(), [this] {
    beast::error_code ignored;
    impl_->foxglove_acceptor.close(ignored);
  });
  for (auto& s : open) s->close();
  open.clear();
  // Give close frames a moment to go out, then stop whatever is still pending.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  impl_->handlers.stop();
  impl_->handlers.join();
  for (auto& t : impl_->io) {
    t->work.reset();
    t->ioc.stop();
  }
  for (auto& t : impl_->io)
    if (t->thread.joinable()) t->thread.join();
}

}  // namespace amsim::net
