#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <system_error>

#include <nlgeo/geometry/atomic_file.hpp>
#include <nlgeo/geometry/errors.hpp>

namespace nlgeo {

namespace fs = std::filesystem;

namespace {

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

/// The directory a target lives in; "." for a bare file name.
fs::path directory_of(const fs::path& path) {
  const fs::path parent = path.parent_path();
  return parent.empty() ? fs::path(".") : parent;
}

/// A short reason and a fix for an errno from creating a file in `dir`.
std::string reason_and_fix(int error, const fs::path& dir) {
  switch (error) {
    case ENOENT:
      return "directory does not exist; create it (mkdir -p " + quoted(dir) + ") or choose another output path";
    case ENOTDIR:
      return "a component of the directory path is not a directory; choose another output path";
    case EACCES:
    case EPERM:
      return "permission denied in directory " + quoted(dir) + "; choose a writable directory or change its permissions";
    case EISDIR:
      return "is a directory; give a file name inside it";
    case EROFS:
      return "read-only file system; choose an output path on a writable file system";
    case ENOSPC:
    case EDQUOT:
      return "no space left on device (or quota exceeded); free space or choose another disk";
    default:
      return std::strerror(error);
  }
}

/// Process-wide sequence number for temporary names. Atomic because several threads may write
/// different outputs into the same directory at once; the pid separates processes.
std::uint64_t next_temporary_number() {
  static std::atomic<std::uint64_t> counter{0};
  return counter.fetch_add(1, std::memory_order_relaxed);
}

/// Writes go to the file a symlink points to, so the rename does not replace the link itself.
fs::path resolve_target(const fs::path& target) {
  std::error_code ec;
  if (fs::is_symlink(fs::symlink_status(target, ec))) {
    const fs::path resolved = fs::weakly_canonical(target, ec);
    if (!ec) return resolved;
  }
  return target;
}

}  // namespace

void ensure_writable_target(const fs::path& path) {
  if (path.empty()) throw OutputError("cannot write output: the output path is empty; give a file name");
  const fs::path dir = directory_of(path);
  std::error_code ec;
  const fs::file_status dir_status = fs::status(dir, ec);
  if (!fs::exists(dir_status)) {
    throw OutputError("cannot write " + quoted(path) + ": directory " + quoted(dir) + " does not exist; create it (mkdir -p " +
                      quoted(dir) + ") or choose another output path");
  }
  if (!fs::is_directory(dir_status)) {
    throw OutputError("cannot write " + quoted(path) + ": " + quoted(dir) + " is not a directory; choose another output path");
  }
  const fs::file_status target_status = fs::status(path, ec);
  if (fs::is_directory(target_status)) {
    throw OutputError("cannot write " + quoted(path) + ": it is a directory; give a file name inside it, e.g. " +
                      quoted(path / "output.vti"));
  }
  if (!path.has_filename()) {
    throw OutputError("cannot write " + quoted(path) +
                      ": the path has no file name (it ends in a "
                      "separator); give a file name");
  }
  if (fs::exists(target_status) && !fs::is_regular_file(target_status)) {
    throw OutputError("cannot write " + quoted(path) +
                      ": it exists and is not a regular file (device, socket or pipe); choose "
                      "another output path");
  }
  if (::access(dir.c_str(), W_OK | X_OK) != 0) {
    const int error = errno;
    throw OutputError("cannot write " + quoted(path) + ": " + reason_and_fix(error, dir));
  }
}

AtomicFile::AtomicFile(fs::path target) : target_(resolve_target(target)) {
  ensure_writable_target(target_);
  const fs::path dir = directory_of(target_);
  const std::string stem = "." + target_.filename().string() + ".tmp." + std::to_string(::getpid()) + ".";
  // O_EXCL makes the name ours alone: a leftover from a crashed process with a recycled pid, or a
  // concurrent writer, is skipped instead of overwritten.
  constexpr int max_attempts = 100;
  for (int attempt = 0;; ++attempt) {
    temporary_ = target_.parent_path() / (stem + std::to_string(next_temporary_number()));
    const int fd = ::open(temporary_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd >= 0) {
      ::close(fd);
      break;
    }
    const int error = errno;
    if (error != EEXIST || attempt + 1 >= max_attempts) {
      throw OutputError("cannot write " + quoted(target_) + ": cannot create temporary file " + quoted(temporary_) + ": " +
                        reason_and_fix(error, dir));
    }
  }
  stream_.open(temporary_, std::ios::out | std::ios::binary | std::ios::trunc);
  if (!stream_) {
    const int error = errno;
    std::error_code ec;
    fs::remove(temporary_, ec);
    throw OutputError("cannot write " + quoted(target_) + ": cannot open temporary file " + quoted(temporary_) + ": " +
                      reason_and_fix(error, dir));
  }
}

AtomicFile::~AtomicFile() {
  if (committed_) return;
  if (stream_.is_open()) stream_.close();
  std::error_code ec;
  fs::remove(temporary_, ec);
}

void AtomicFile::commit() {
  if (committed_) throw std::logic_error("AtomicFile::commit() called twice for " + quoted(target_));
  stream_.flush();
  if (!stream_) {
    throw OutputError("cannot write " + quoted(target_) + ": writing the temporary file " + quoted(temporary_) +
                      " failed (no space left on device, quota or I/O error); free space or "
                      "choose another output path");
  }
  stream_.close();
  if (stream_.fail()) {
    throw OutputError("cannot write " + quoted(target_) + ": closing the temporary file " + quoted(temporary_) +
                      " failed (no space left on device or I/O error); free space or choose "
                      "another output path");
  }
  std::error_code ec;
  fs::rename(temporary_, target_, ec);
  if (ec) {
    throw OutputError("cannot write " + quoted(target_) + ": renaming " + quoted(temporary_) +
                      " onto it failed: " + reason_and_fix(ec.value(), directory_of(target_)));
  }
  committed_ = true;
}

}  // namespace nlgeo
