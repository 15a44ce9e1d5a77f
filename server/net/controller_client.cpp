#include "server/net/controller_client.hpp"

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>

#include <regex>
#include <stdexcept>

namespace amsim::net {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

struct ControllerClient::Impl {
  asio::io_context io;
  websocket::stream<tcp::socket> ws{io};
  beast::flat_buffer buffer;
};

ControllerClient::ControllerClient(const std::string& server, const std::string& session, const std::string& token)
    : impl_(std::make_unique<Impl>()) {
  static const std::regex url(R"(^(?:(?:http|ws)://)?([^:/]+)(?::(\d+))?/?$)");
  std::smatch m;
  if (!std::regex_match(server, m, url))
    throw std::runtime_error("--server '" + server + "' must look like http://HOST:PORT");
  const std::string host = m[1];
  const std::string port = m[2].matched ? std::string(m[2]) : "8080";
  try {
    tcp::resolver resolver(impl_->io);
    asio::connect(impl_->ws.next_layer(), resolver.resolve(host, port));
    impl_->ws.next_layer().set_option(tcp::no_delay(true));  // one small message per instant
    if (!token.empty())
      impl_->ws.set_option(websocket::stream_base::decorator([token](websocket::request_type& req) {
        req.set(beast::http::field::authorization, "Bearer " + token);
      }));
    impl_->ws.read_message_max(16u << 20);
    impl_->ws.handshake(host + ":" + port, "/api/sessions/" + session + "/control");
  } catch (const beast::system_error& e) {
    throw std::runtime_error("cannot open the controller socket of session " + session + " at " + host + ":" +
                             port + ": " + e.code().message());
  }
  impl_->ws.text(true);
}

ControllerClient::~ControllerClient() = default;

std::optional<std::string> ControllerClient::read() {
  beast::error_code ec;
  impl_->buffer.consume(impl_->buffer.size());
  impl_->ws.read(impl_->buffer, ec);
  if (ec) return std::nullopt;
  return beast::buffers_to_string(impl_->buffer.data());
}

void ControllerClient::write(const std::string& text) {
  beast::error_code ec;
  impl_->ws.write(asio::buffer(text), ec);
  if (ec) throw std::runtime_error("the controller socket failed: " + ec.message());
}

}  // namespace amsim::net
