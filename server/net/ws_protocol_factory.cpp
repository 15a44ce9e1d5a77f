#include "server/net/ws_protocol_factory.hpp"

#include "server/io/json_text.hpp"
#include "server/net/api_error.hpp"
#include "server/net/control_protocol.hpp"
#include "server/net/controller_protocol.hpp"
#include "server/net/foxglove_protocol.hpp"
#include "server/net/stream_protocol.hpp"

namespace amsim::net {

namespace {

// A connection refused after its handshake: the error frame that says why, then the close.
class RefusedProtocol final : public WsProtocol {
 public:
  RefusedProtocol(std::shared_ptr<engine::ClientChannel> channel, std::string error)
      : channel_(std::move(channel)), error_(std::move(error)) {}
  void onOpen() override { channel_->pushEvent(std::make_shared<const std::string>(std::move(error_))); }
  void onText(std::string_view) override {}
  void onBinary(std::string_view) override {}
  bool closeWhenFlushed() const override { return true; }

 private:
  std::shared_ptr<engine::ClientChannel> channel_;
  std::string error_;
};

}  // namespace

std::size_t wsQueueFrames(const WsTarget& target, std::size_t client_queue) {
  return client_queue * (target.kind == WsTarget::Kind::kFoxglove ? foxglove::kMessagesPerSample : 1);
}

std::unique_ptr<WsProtocol> makeWsProtocol(const WsTarget& target, engine::SessionManager& sessions,
                                           foxglove::ChannelRegistry& foxglove_channels,
                                           std::shared_ptr<engine::ClientChannel> channel) {
  switch (target.kind) {
    case WsTarget::Kind::kControl:
      return std::make_unique<ControlProtocol>(sessions, std::move(channel));
    case WsTarget::Kind::kFoxglove:
      return std::make_unique<FoxgloveProtocol>(foxglove_channels, sessions, std::move(channel), target.session,
                                                target.hz);
    case WsTarget::Kind::kController: {
      std::shared_ptr<engine::Session> session;
      try {
        session = sessions.get(target.session);
      } catch (...) {
        return std::make_unique<RefusedProtocol>(std::move(channel), io::toText(errorFrameForCurrentException()));
      }
      return std::make_unique<ControllerProtocol>(std::move(session), std::move(channel), target.controller_format);
    }
    case WsTarget::Kind::kStream:
      break;
  }
  return std::make_unique<StreamProtocol>(sessions, std::move(channel), target.session, target.hz);
}

}  // namespace amsim::net
