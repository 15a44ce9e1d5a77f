// What every connection of an HttpServer shares: configuration, the API, the Foxglove
// channel ids, and the live WebSocket connections (so that stop() can close them). Internal
// to the Beast front (http_server.cpp, http_session, ws_session).
#pragma once

#include "server/engine/session_manager.hpp"
#include "server/net/foxglove_channels.hpp"
#include "server/net/http_server.hpp"
#include "server/net/router.hpp"

#include <boost/asio/thread_pool.hpp>

#include <map>
#include <memory>
#include <mutex>

namespace amsim::net {

class WsSession;

struct SharedState {
  SharedState(const ServerConfig& c, Router& r, engine::SessionManager& s) : config(c), router(r), sessions(s) {}
  const ServerConfig config;
  Router& router;
  engine::SessionManager& sessions;
  foxglove::ChannelRegistry foxglove_channels;
  std::mutex mutex;
  std::map<const WsSession*, std::weak_ptr<WsSession>> websockets;
  bool stopping = false;
  boost::asio::thread_pool* handlers = nullptr;  // runs the API's request handlers (HttpServer::Impl owns it)
};

}  // namespace amsim::net
