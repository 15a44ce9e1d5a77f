// The readers' connections to DIR/runs.db, lent one per read. SQLite in WAL mode lets
// readers run side by side on their own connections while the writer commits; with one
// shared connection a long read (every sample of a long run from a file larger than the
// page cache) held every other reader (a run's status, the session list) behind it for a
// minute. The pool opens a read-only connection when every open one is lent, up to a
// bound, and keeps it for the next reader; past the bound a reader waits for one back.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <filesystem>
#include <memory>
#include <mutex>
#include <vector>

namespace amsim::archive {

class RunStore;
class StudyStore;

class ReaderPool {
  struct Reader;

 public:
  // Opens the first connection now, so that an archive a reader cannot read (another
  // schema version, not a database) is refused at once. Throws as openForReading().
  ReaderPool(std::filesystem::path file, bool require_current_schema, std::size_t max_connections);
  ~ReaderPool();
  ReaderPool(const ReaderPool&) = delete;
  ReaderPool& operator=(const ReaderPool&) = delete;

  // One connection for as long as the lease lives; it is the caller's alone.
  class Lease {
   public:
    Lease(Lease&& other) noexcept;
    Lease& operator=(Lease&&) = delete;
    ~Lease();
    RunStore& runs();
    StudyStore& studies();

   private:
    friend class ReaderPool;
    Lease(const ReaderPool* pool, std::unique_ptr<Reader> reader);
    const ReaderPool* pool_;
    std::unique_ptr<Reader> reader_;
  };

  // Lends an idle connection, opens one if all are lent and the bound allows, or waits.
  Lease acquire() const;

  std::size_t maxConnections() const { return max_connections_; }
  std::size_t opened() const;  // connections open now (idle or lent)
  std::size_t lent() const;

 private:
  std::unique_ptr<Reader> open() const;
  void giveBack(std::unique_ptr<Reader> reader) const;

  const std::filesystem::path file_;
  const bool require_current_schema_;
  const std::size_t max_connections_;
  mutable std::mutex mutex_;
  mutable std::condition_variable returned_;
  mutable std::vector<std::unique_ptr<Reader>> idle_;
  mutable std::size_t opened_ = 0;  // idle + lent + being opened
  mutable std::size_t lent_ = 0;
};

}  // namespace amsim::archive
