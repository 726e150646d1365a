// Crash-safe output files: write to a temporary next to the target, rename onto it on success.
//
// Every nlgeo writer goes through AtomicFile so that a failed, interrupted or rejected write never
// leaves a truncated file where a reader (ParaView, a later pipeline stage) would pick it up. The
// rename is atomic on POSIX file systems because the temporary lives in the target's directory.
#pragma once

#include <filesystem>
#include <fstream>
#include <ostream>

namespace nlgeo {

/// Throws OutputError early when `path` cannot possibly be written: the path is empty, its parent
/// directory does not exist or is not a directory, the target itself is a directory, or the
/// parent directory is not writable by this process.
///
/// @param path  file to be (over)written; a relative path is resolved against the current
///              directory, an empty parent means the current directory.
/// @throw OutputError naming the path, the reason and the fix.
void ensure_writable_target(const std::filesystem::path& path);

/// A binary output file that appears at its target path only when commit() succeeds.
///
/// The constructor creates ".<name>.tmp.<pid>.<counter>" in the target's directory; stream()
/// writes into it; commit() flushes, checks the stream, closes and renames it onto the target
/// (replacing any existing file). If commit() is not reached — an exception mid-write, an early
/// return — the destructor removes the temporary and leaves a previous target untouched.
///
/// The replaced file gets the permissions of a newly created file (0666 & ~umask), not those of
/// the file it replaces. The data are not fsync'ed: the rename is atomic against process crashes,
/// not against power loss.
///
/// Not copyable or movable: the object owns the temporary's lifetime.
class AtomicFile {
 public:
  /// Opens the temporary for `target` in binary, truncating mode.
  ///
  /// @param target  final file path; its directory must exist (see ensure_writable_target).
  /// @throw OutputError when the target is not writable (reasons as for ensure_writable_target) or
  ///        the temporary cannot be created (message carries strerror of the failure).
  explicit AtomicFile(std::filesystem::path target);

  /// Removes the temporary unless commit() succeeded. Never throws.
  ~AtomicFile();

  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  AtomicFile(AtomicFile&&) = delete;
  AtomicFile& operator=(AtomicFile&&) = delete;

  /// The binary stream writing into the temporary. Valid until commit() or destruction.
  std::ostream& stream() { return stream_; }

  /// Flushes and closes the temporary and renames it onto the target.
  ///
  /// On failure the temporary is still removed by the destructor and the target is unchanged.
  /// @throw OutputError when a write failed (disk full, I/O error), the close failed or the rename
  ///        failed; the message names both paths and the reason.
  /// @throw std::logic_error when called a second time.
  void commit();

  /// The path the data will have after commit().
  const std::filesystem::path& target() const { return target_; }
  /// The temporary being written (same directory as the target). Libraries that only write by
  /// path (OpenVDB, assimp's exporters) may write this file themselves before commit().
  const std::filesystem::path& temporary() const { return temporary_; }
  /// True once commit() has succeeded.
  bool committed() const { return committed_; }

 private:
  std::filesystem::path target_;
  std::filesystem::path temporary_;
  std::ofstream stream_;
  bool committed_ = false;
};

}  // namespace nlgeo
