// Which WsProtocol speaks an upgrade Router::resolveUpgrade accepted, and how many frames
// its connection's channel holds.
#pragma once

#include "server/engine/client_channel.hpp"
#include "server/engine/session_manager.hpp"
#include "server/net/foxglove_channels.hpp"
#include "server/net/router.hpp"
#include "server/net/ws_protocol.hpp"

#include <cstddef>
#include <memory>

namespace amsim::net {

// The channel size for `client_queue` samples (--client-queue counts samples): a Foxglove
// client gets up to four messages per sample (Time, state, control, tf), so its queue holds
// as many samples as a stream client's.
std::size_t wsQueueFrames(const WsTarget& target, std::size_t client_queue);

// The protocol of `target`, pushing into `channel`. A controller socket for a session that
// cannot be had (unknown, archived) gets a protocol that only sends the error frame and
// closes.
std::unique_ptr<WsProtocol> makeWsProtocol(const WsTarget& target, engine::SessionManager& sessions,
                                           foxglove::ChannelRegistry& foxglove_channels,
                                           std::shared_ptr<engine::ClientChannel> channel);

}  // namespace amsim::net
