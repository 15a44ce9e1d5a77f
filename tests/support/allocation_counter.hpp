// Counts the heap allocations a piece of code makes, to prove a hot path allocates nothing.
// Linking this object replaces the global operator new family and malloc, calloc, realloc
// and the aligned allocations (Eigen and C code allocate with malloc, not new) for the whole
// test binary; they count while an AllocationCounter is alive.
#pragma once

namespace amsim::test {

class AllocationCounter {
 public:
  AllocationCounter();   // starts counting from 0
  ~AllocationCounter();  // stops
  AllocationCounter(const AllocationCounter&) = delete;
  AllocationCounter& operator=(const AllocationCounter&) = delete;
  long count() const;
};

}  // namespace amsim::test
