// Follows the shape of Beast's advanced server example (listener, HTTP session, WebSocket
// session, shared state; connections kept alive by their handlers), with the unbounded send
// queue replaced by engine::ClientChannel. One file per role: this one the listener and
// the I/O threads, net/http_session the HTTP connection, net/ws_session the WebSocket
// connection (what it speaks is a net/ws_protocol), net/wake_queue the batched wakes,
// net/shared_state what connections share. Each I/O thread runs its own io_context and a
// connection lives on one of them, so a connection's handlers are serialized without a
// strand. Telemetry fan-out is the hot path (one session, a thousand clients, 60 frames a
// second each): a session's worker hands a frame to every client's channel, and the wake
// of each idle client is batched per I/O thread (WakeQueue) so that one post to the thread
// starts the writes of every client that became ready in that burst. The API's request
// handlers run on a separate pool, so a long request never stalls a thread's telemetry.
#include "server/net/http_server.hpp"

#include "server/net/beast_names.hpp"
#include "server/net/http_session.hpp"
#include "server/net/shared_state.hpp"
#include "server/net/wake_queue.hpp"
#include "server/net/ws_session.hpp"
#include "server/sys/realtime_scheduling.hpp"
#include "server/sys/thread_name.hpp"

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/thread_pool.hpp>
#include <boost/beast/core.hpp>

#include <algorithm>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

namespace amsim::net {

namespace {

// One I/O thread's event loop and its wake queue.
struct IoThread {
  IoThread() : ioc(1), work(ioc.get_executor()), wakes(ioc) {}
  asio::io_context ioc;
  asio::executor_work_guard<asio::io_context::executor_type> work;  // run() waits for connections
  WakeQueue wakes;
  std::thread thread;
};

}  // namespace

// ---------------------------------------------------------------------------------------
struct HttpServer::Impl {
  Impl(const ServerConfig& config, Router& router, engine::SessionManager& sessions)
      : shared(std::make_shared<SharedState>(config, router, sessions)),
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

  std::shared_ptr<SharedState> shared;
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
