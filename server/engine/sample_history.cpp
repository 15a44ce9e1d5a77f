#include "server/engine/sample_history.hpp"

#include <algorithm>

namespace amsim::engine {

SampleHistory::SampleHistory(std::size_t capacity, std::uint64_t every_steps)
    : capacity_(capacity), every_steps_(every_steps) {
  // Grows to capacity as samples arrive, so a short session never holds a full ring.
  ring_.reserve(std::min<std::size_t>(capacity_, 1024));
}

void SampleHistory::record(const sim::Sample& s) {
  if (s.step % every_steps_ != 0 || capacity_ == 0) return;
  if (ring_.size() < capacity_) {
    ring_.push_back(s);
  } else {
    ring_[head_] = s;
    head_ = (head_ + 1) % ring_.size();
  }
  ++recorded_;
}

io::SampleSet SampleHistory::pick(const SampleQuery& query) const {
  io::SampleSet set{"memory", ring_.size(), capacity_, every_steps_, {}};
  SamplePicker picker(query);
  for (std::size_t i = 0; i < ring_.size(); ++i) {
    const sim::Sample& s = ring_[(head_ + i) % ring_.size()];
    if (picker.wants(s)) set.samples.push_back(s);
  }
  return set;
}

}  // namespace amsim::engine
