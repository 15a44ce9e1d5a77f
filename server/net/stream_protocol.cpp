#include "server/net/stream_protocol.hpp"

#include "server/io/json_text.hpp"
#include "server/net/api_error.hpp"

namespace amsim::net {

StreamProtocol::StreamProtocol(engine::SessionManager& sessions, std::shared_ptr<engine::ClientChannel> channel,
                               std::string session, double hz)
    : sessions_(sessions), channel_(std::move(channel)), session_id_(std::move(session)), hz_(hz) {}

void StreamProtocol::onOpen() {
  try {
    session_ = sessions_.get(session_id_);
    session_->subscribe(channel_, hz_);
  } catch (...) {
    channel_->pushEvent(std::make_shared<const std::string>(io::toText(errorFrameForCurrentException())));
  }
}

void StreamProtocol::onClose() {
  if (session_) session_->unsubscribe(channel_->id());
  session_.reset();
}

}  // namespace amsim::net
