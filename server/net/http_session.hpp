// One HTTP connection (Beast): keep-alive requests with size limits and read timeouts, each
// answered by the Router on the handlers' pool and written back on the connection's I/O
// thread; an upgrade the Router accepts becomes a WsSession on the same thread. Internal to
// the Beast front.
#pragma once

#include "server/net/beast_names.hpp"
#include "server/net/shared_state.hpp"
#include "server/net/wake_queue.hpp"


#include <cstddef>
#include <memory>
#include <optional>
#include <vector>

namespace amsim::net {

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  // `foxglove_only`: the --foxglove-listen port, where every upgrade is a Foxglove client.
  // `wakes`: the queue of the I/O thread that runs `socket`'s executor.
  HttpSession(tcp::socket&& socket, std::shared_ptr<SharedState> shared, WakeQueue& wakes,
              bool foxglove_only);

  void run();

 private:
  using Response = http::response<http::string_body>;

  void doRead();
  void onRead(beast::error_code ec, std::size_t);
  void send(Response res);
  // Answers a request that could not be (fully) read, then closes; the rest of what the
  // client sends is drained first so it sees the answer instead of a reset connection.
  void sendClosing(const HttpResponse& r);
  void onWrite(bool close, beast::error_code ec, std::size_t);
  void drain();
  void doClose();

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::shared_ptr<SharedState> shared_;
  WakeQueue& wakes_;
  std::optional<http::request_parser<http::string_body>> parser_;
  Response response_;
  bool draining_ = false;
  const bool foxglove_only_;
  std::vector<char> drain_buffer_;
  std::size_t drained_ = 0;
};

}  // namespace amsim::net
