#include "server/engine/sample_history.hpp"


namespace amsim::engine {

SampleHistory::SampleHistory(std::size_t capacity, std::uint64_t every_steps)
    : capacity_(capacity), every_steps_(every_steps) {
  // The whole ring is reserved at once, so it never moves: growing it by doubling copied
  // up to 5 MB on the simulation worker, which every session sharing that worker waited
  // for. Reserving only maps address space; a page takes memory when a sample first
  // lands on it, so a short session still holds only the samples it recorded.
  ring_.reserve(capacity_);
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
