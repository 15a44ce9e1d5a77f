// The data dir's lock, DIR/amsim.lock: a server holds it exclusively (flock) for as long as
// it runs, so two servers never share a data dir and a reader can tell whether a run in
// state "running" is live or was interrupted. The kernel releases it even after kill -9.
#pragma once

#include <filesystem>
#include <utility>

namespace amsim::archive {

// Owns one open file descriptor and closes it exactly once.
class FileDescriptor {
 public:
  explicit FileDescriptor(int fd = -1) : fd_(fd) {}
  ~FileDescriptor();
  FileDescriptor(FileDescriptor&& other) noexcept : fd_(other.release()) {}
  FileDescriptor& operator=(FileDescriptor&& other) noexcept;
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;

  bool valid() const { return fd_ >= 0; }
  int get() const { return fd_; }
  int release() {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }

 private:
  int fd_;
};

class DataDirLock {
 public:
  // Takes the lock exclusively, then writes and removes a 256 KiB probe file so that a
  // read-only or full file system is reported at start. Throws ArchiveError naming the
  // directory and the cause (in use by another server, read-only, no space).
  static DataDirLock acquire(const std::filesystem::path& dir);
  // Whether a server holds the lock now; a reader only peeks and never keeps it.
  static bool heldByServer(const std::filesystem::path& dir);

 private:
  explicit DataDirLock(FileDescriptor fd) : fd_(std::move(fd)) {}
  FileDescriptor fd_;
};

}  // namespace amsim::archive
