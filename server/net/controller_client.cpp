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

ControllerClient::ControllerClient(const std::string& server, const std::string& session, const std::string& token,
                                   const std::string& query)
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
    websocket::response_type response;
    beast::error_code ec;
    impl_->ws.handshake(response, host + ":" + port,
                        "/api/sessions/" + session + "/control" + (query.empty() ? "" : "?" + query), ec);
    if (ec) {
      // A refused upgrade's body says why (an unknown session, an unknown field, ...).
      const std::string why = response.body().empty() ? ec.message() : response.body();
      throw std::runtime_error("cannot open the controller socket of session " + session + " at " + host + ":" +
                               port + ": " + why);
    }
  } catch (const beast::system_error& e) {
    throw std::runtime_error("cannot open the controller socket of session " + session + " at " + host + ":" +
                             port + ": " + e.code().message());
  }
  impl_->ws.text(true);
}

ControllerClient::~ControllerClient() = default;

std::optional<ControllerClient::Message> ControllerClient::read() {
  beast::error_code ec;
  impl_->buffer.consume(impl_->buffer.size());
  impl_->ws.read(impl_->buffer, ec);
  if (ec) return std::nullopt;
  return Message{beast::buffers_to_string(impl_->buffer.data()), impl_->ws.got_binary()};
}

void ControllerClient::write(const std::string& text) {
  beast::error_code ec;
  impl_->ws.text(true);
  impl_->ws.write(asio::buffer(text), ec);
  if (ec) throw std::runtime_error("the controller socket failed: " + ec.message());
}

void ControllerClient::writeBinary(const char* data, std::size_t size) {
  beast::error_code ec;
  impl_->ws.binary(true);
  impl_->ws.write(asio::buffer(data, size), ec);
  if (ec) throw std::runtime_error("the controller socket failed: " + ec.message());
}

}  // namespace amsim::net
