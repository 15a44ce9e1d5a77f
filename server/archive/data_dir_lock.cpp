#include "server/archive/data_dir_lock.hpp"

#include "server/archive/archive_options.hpp"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <string>
#include <sys/file.h>
#include <unistd.h>

namespace amsim::archive {

namespace {

std::filesystem::path lockPath(const std::filesystem::path& dir) { return dir / "amsim.lock"; }

ArchiveError cannotWrite(const std::filesystem::path& dir, const std::string& cause, const char* advice) {
  return ArchiveError("cannot write in the data dir " + dir.string() + ": " + cause + " (" + advice + ")");
}

// SQLite reports a full disk only when a page must be written; a probe of a few pages
// says so at start, where the operator sees it, rather than at a session's first chunk.
void probeWritable(const std::filesystem::path& dir) {
  const auto probe = dir / ".write-probe";
  const std::string block(256 * 1024, '\0');
  ssize_t written = 0;
  int err = 0;
  bool synced = false;
  {
    FileDescriptor fd(::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
    if (!fd.valid()) throw cannotWrite(dir, std::strerror(errno), "choose a writable --data-dir, or --no-archive");
    written = ::write(fd.get(), block.data(), block.size());
    err = errno;
    synced = written == static_cast<ssize_t>(block.size()) && ::fsync(fd.get()) == 0;
  }
  ::unlink(probe.c_str());
  if (!synced) {
    const bool short_write = written >= 0 && written < static_cast<ssize_t>(block.size());
    throw cannotWrite(dir, short_write ? std::string("no space left on device") : std::strerror(err),
                      "free space, choose another --data-dir, or --no-archive");
  }
}

}  // namespace

FileDescriptor::~FileDescriptor() {
  if (fd_ >= 0) ::close(fd_);
}

FileDescriptor& FileDescriptor::operator=(FileDescriptor&& other) noexcept {
  if (this != &other) {
    FileDescriptor old(release());
    fd_ = other.release();
  }
  return *this;
}

DataDirLock DataDirLock::acquire(const std::filesystem::path& dir) {
  FileDescriptor fd(::open(lockPath(dir).c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644));
  if (!fd.valid()) throw cannotWrite(dir, std::strerror(errno), "choose a writable --data-dir, or --no-archive");
  if (::flock(fd.get(), LOCK_EX | LOCK_NB) != 0)
    throw ArchiveError("the data dir " + dir.string() +
                       " is in use by another amsim serve; give this one its own --data-dir");
  probeWritable(dir);
  return DataDirLock(std::move(fd));
}

bool DataDirLock::heldByServer(const std::filesystem::path& dir) {
  FileDescriptor fd(::open(lockPath(dir).c_str(), O_RDONLY | O_CLOEXEC));
  return fd.valid() && ::flock(fd.get(), LOCK_SH | LOCK_NB) != 0;
}

}  // namespace amsim::archive
