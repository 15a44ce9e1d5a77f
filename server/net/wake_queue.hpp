// The WebSocket clients of one I/O thread whose channels got a frame while their writer was
// idle. The first wake of a burst posts one drain to the thread; the rest only join the
// list, so a frame fanned out to a thousand clients costs a few posts rather than a
// thousand (each a handler allocation on the session's thread plus a scheduler lock).
// Wakes come from any thread (session workers, other I/O threads); drain() runs on this
// queue's thread, where its clients' handlers run, so it may start their writes directly.
#pragma once

#include <boost/asio/io_context.hpp>

#include <memory>
#include <mutex>
#include <vector>

namespace amsim::net {

class WsSession;

class WakeQueue {
 public:
  explicit WakeQueue(boost::asio::io_context& ioc) : ioc_(ioc) {}

  void wake(std::weak_ptr<WsSession> session);

 private:
  static void postDrain(void* queue);
  void drain();

  boost::asio::io_context& ioc_;
  std::mutex mutex_;
  std::vector<std::weak_ptr<WsSession>> ready_;
  bool drain_posted_ = false;
  std::vector<std::weak_ptr<WsSession>> draining_;  // only touched by drain(); keeps its capacity
};

}  // namespace amsim::net
