#include "server/archive/retention.hpp"

#include "server/log/log.hpp"

namespace amsim::archive {

void deleteOldestEndedRuns(RunStore& store, std::uint64_t max_bytes, std::vector<std::string>& deleted) {
  if (store.usedBytes() <= max_bytes) return;
  // Deleting down to 90 % rather than to the limit keeps retention from running again
  // at the next chunk.
  const std::uint64_t target = max_bytes / 10 * 9;
  std::uint64_t removed = 0;
  while (store.usedBytes() > target) {
    const auto oldest = store.oldestEndedRun();
    if (!oldest) break;
    store.deleteRun(*oldest);
    deleted.push_back(*oldest);
    ++removed;
  }
  store.releaseFreePages();
  if (removed > 0) log::info("archive_retention", {{"deleted_runs", removed}, {"max_bytes", max_bytes}});
}

}  // namespace amsim::archive
