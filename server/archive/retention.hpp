// Retention: keeps the database near --archive-max-mb by deleting whole ended runs,
// oldest first, down to 90 % of the limit. Live runs are never deleted, so when they
// alone exceed the limit the archive keeps growing (the limit is soft).
#pragma once

#include "server/archive/run_store.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace amsim::archive {

// Does nothing while the database uses at most `max_bytes`. Appends each deleted run's id
// to `deleted` as it goes, so that after a failure (an exception) the caller still knows
// which runs are gone.
void deleteOldestEndedRuns(RunStore& store, std::uint64_t max_bytes, std::vector<std::string>& deleted);

}  // namespace amsim::archive
