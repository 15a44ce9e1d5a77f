#include "server/net/wake_queue.hpp"

#include "server/net/ws_session.hpp"
#include "server/sys/wake_batch.hpp"

#include <boost/asio/post.hpp>

namespace amsim::net {

void WakeQueue::wake(std::weak_ptr<WsSession> session) {
  {
    std::lock_guard lock(mutex_);
    ready_.push_back(std::move(session));
    if (drain_posted_) return;
    drain_posted_ = true;
  }
  // A worker advancing the sessions due at a tick holds the wake until it has pushed
  // them all (sys::WakeBatch): the thread then wakes once for the whole tick.
  if (sys::WakeBatch::hold(this, &WakeQueue::postDrain)) return;
  postDrain(this);
}

void WakeQueue::postDrain(void* queue) {
  auto* self = static_cast<WakeQueue*>(queue);
  boost::asio::post(self->ioc_, [self] { self->drain(); });
}

void WakeQueue::drain() {
  {
    std::lock_guard lock(mutex_);
    draining_.swap(ready_);
    drain_posted_ = false;
  }
  for (auto& weak : draining_)
    if (auto session = weak.lock()) session->onWake();
  draining_.clear();
}

}  // namespace amsim::net
