// The solve job's output directory: files are staged and moved in only when the run is complete,
// one run at a time owns the directory, and runs that cannot fit their output are refused early.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <nlgeo/geometry/vtk_writer.hpp>
#include <nlgeo/nonlocal/problem.hpp>

#include "apps/common/scene.hpp"

namespace nlgeo::app {

class DirectoryLock;

// Output staging: every file goes into DIR/.nlgeo-partial-<pid>/ and is moved into DIR only when
// the run is complete; the destructor removes the staging directory of a failed run. One run at a
// time owns DIR: an exclusive lock on DIR/.nlgeo-lock, so a second run into the same directory
// refuses at once instead of mixing its files with the first one's.

class OutputStaging {
 public:
  /// Creates `dir` (and its parents) if needed, locks it and makes the staging directory.
  /// @throw OutputError when the directory cannot be made, locked or written, holds one of the
  ///        run's `inputs`, or another run is writing into it.
  OutputStaging(std::filesystem::path dir, const std::vector<std::filesystem::path>& inputs);
  ~OutputStaging();
  OutputStaging(const OutputStaging&) = delete;
  OutputStaging& operator=(const OutputStaging&) = delete;

  /// Where to write `name` now.
  std::filesystem::path path(const std::string& name);
  /// Moves every staged file into the output directory, report last; removes files of an earlier
  /// run with the same naming scheme that this run did not write (stale time-series frames).
  void commit(const std::string& report_name);
  const std::vector<std::string>& names() const { return names_; }
  /// The staging directory itself (the other ranks of a distributed MPI run write their pieces
  /// into it; the writer names them with path()).
  const std::filesystem::path& directory() const { return staging_; }
  /// Bytes free for this run on the output directory's file system.
  std::uintmax_t available_bytes() const;

 private:
  /// A failed run leaves none of the directories it created behind (only empty ones are removed).
  void remove_created();

  std::filesystem::path dir_, staging_, first_created_;
  std::unique_ptr<DirectoryLock> lock_;
  std::vector<std::string> names_;
  bool created_ = false, committed_ = false;
};

/// A transient run whose frames would not fit on the output's disk is refused before it steps
/// (it would fail, or fill the disk, hours later): frames × (the arrays of a frame + header).
/// `points`: frames at the points (.vtp), else on the grid's box (.vti); `dt`: the step the run
/// will take (time.dt, or the auto step) to `t_end`; `output_every`: time.output_every.
/// @throw OutputError naming the frames, their size, the space free and the output_every that fits.
void refuse_frames_beyond_disk(const System& sys, bool points, double dt, double t_end, int output_every,
                               const std::vector<DenseArray>& static_arrays, bool solution, bool error, std::uintmax_t available,
                               const std::filesystem::path& dir);

}  // namespace nlgeo::app
