#include "server/engine/sample_history.hpp"

namespace amsim::engine {

SampleHistory::SampleHistory(std::size_t capacity, std::uint64_t every_steps)
    : capacity_(capacity), every_steps_(every_steps) {
  // Only the block pointers up front (80 for the default 10,000 samples), so taking a block
  // never moves the others.
  blocks_.reserve((capacity_ + kBlockSamples - 1) / kBlockSamples);
}

void SampleHistory::record(const sim::Sample& s) {
  if (s.step % every_steps_ != 0 || capacity_ == 0 || released_) return;
  if (size_ < capacity_) {
    if (size_ % kBlockSamples == 0) blocks_.push_back(std::make_unique<sim::Sample[]>(kBlockSamples));
    at(size_++) = s;
  } else {
    at(head_) = s;
    head_ = (head_ + 1) % capacity_;
  }
  ++recorded_;
}

io::SampleSet SampleHistory::pick(const SampleQuery& query) const {
  io::SampleSet set{"memory", size_, capacity_, every_steps_, {}, {}, {}};
  SamplePicker picker(query);
  for (std::size_t i = 0; i < size_; ++i) {
    const sim::Sample& s = at((head_ + i) % size_);
    if (picker.wants(s)) set.samples.push_back(s);
  }
  return set;
}

void SampleHistory::release() {
  blocks_.clear();
  blocks_.shrink_to_fit();
  size_ = 0;
  head_ = 0;
  released_ = true;
}

}  // namespace amsim::engine
