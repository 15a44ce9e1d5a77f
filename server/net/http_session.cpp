#include "server/net/http_session.hpp"

#include "amsim/version.hpp"
#include "server/net/ws_session.hpp"

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>

#include <algorithm>
#include <cctype>
#include <string>

namespace amsim::net {

namespace {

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

}  // namespace

HttpSession::HttpSession(tcp::socket&& socket, std::shared_ptr<SharedState> shared, WakeQueue& wakes,
                         bool foxglove_only)
    : stream_(std::move(socket)), shared_(std::move(shared)), wakes_(wakes), foxglove_only_(foxglove_only) {}

void HttpSession::run() {
  asio::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::doRead, shared_from_this()));
}

void HttpSession::doRead() {
  parser_.emplace();
  parser_->header_limit(16 * 1024);
  parser_->body_limit(shared_->config.max_body);
  stream_.expires_after(shared_->config.read_timeout);
  http::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::onRead, shared_from_this()));
}

void HttpSession::onRead(beast::error_code ec, std::size_t) {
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
    } catch (...) {  // handle() answers everything; never let a request take a thread down
      r = errorResponseForCurrentException();
    }
    asio::post(self->stream_.get_executor(), [self, res = toBeast(r, version, keep_alive, head)]() mutable {
      self->send(std::move(res));
    });
  });
}

void HttpSession::send(Response res) {
  response_ = std::move(res);
  stream_.expires_after(shared_->config.read_timeout);
  http::async_write(stream_, response_,
                    beast::bind_front_handler(&HttpSession::onWrite, shared_from_this(), response_.need_eof()));
}

void HttpSession::sendClosing(const HttpResponse& r) {
  draining_ = true;
  send(toBeast(r, 11, false, false));
}

void HttpSession::onWrite(bool close, beast::error_code ec, std::size_t) {
  if (ec) return doClose();
  if (close || draining_) {
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    if (draining_) return drain();
    return;
  }
  doRead();
}

void HttpSession::drain() {
  drain_buffer_.resize(64 * 1024);
  stream_.expires_after(std::chrono::seconds(2));
  stream_.async_read_some(asio::buffer(drain_buffer_), [self = shared_from_this()](beast::error_code ec, std::size_t n) {
    self->drained_ += n;
    if (ec || self->drained_ > 64 * self->shared_->config.max_body) return self->doClose();
    self->drain();
  });
}

void HttpSession::doClose() {
  beast::error_code ignored;
  stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
  stream_.socket().close(ignored);
}

}  // namespace amsim::net
