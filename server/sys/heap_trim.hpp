// Gives the heap's free pages back to the system. glibc keeps memory freed by a thread in
// that thread's arena and returns it only from the top of each heap, so a server that
// creates and ends sessions for months holds the high-water mark of every arena, scattered
// with holes, as resident memory; malloc_trim releases the free pages inside the heaps too.
#pragma once

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace amsim::sys {

// True when something was released. A no-op where the C library has no malloc_trim.
inline bool returnFreeHeapToSystem() {
#if defined(__GLIBC__)
  return ::malloc_trim(0) != 0;
#else
  return false;
#endif
}

}  // namespace amsim::sys
