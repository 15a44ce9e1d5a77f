// How an archive is opened, and the one error it reports when it cannot be opened or
// written. Shared by the facade (SqliteArchive) and the parts it is built from.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <stdexcept>

namespace amsim::archive {

// The archive cannot be opened or written; the message says where and why.
class ArchiveError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class OpenMode {
  kServer,     // read-write, takes the data dir's lock, records runs
  kReadOnly,   // `amsim runs list|show|export`
  kMaintain,   // `amsim runs delete`: read-write without recording
};

struct ArchiveOptions {
  std::filesystem::path dir = "data";
  OpenMode mode = OpenMode::kServer;
  std::size_t max_queue_samples = 262144;  // about 160 MiB of queued samples
  std::uint64_t max_bytes = 0;             // retention limit of the database (0 = none)
  std::chrono::milliseconds batch_interval{100};
  std::chrono::milliseconds retention_interval{2000};  // between size checks
  // How long a batch waits for a database locked by another process (tried again every
  // batch_interval, each try waiting up to SQLite's busy timeout) before it fails.
  std::chrono::milliseconds locked_retry_limit{30000};
  // Read-only connections readers may hold at once (reader_pool.hpp): the API's handler
  // threads, the backfill and the housekeeping each read on their own.
  std::size_t max_reader_connections = 4;
};

}  // namespace amsim::archive
