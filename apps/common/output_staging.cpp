#include "apps/common/output_staging.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/solver.hpp>

#include "apps/common/geometry_warnings.hpp"

namespace nlgeo::app {

namespace fs = std::filesystem;

/// An exclusive, non-blocking flock on `path`, released (and the file removed) on destruction.
class DirectoryLock {
 public:
  explicit DirectoryLock(const fs::path& path) : path_(path) {
    for (int attempt = 0; attempt < 8; ++attempt) {
      fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
      if (fd_ < 0)
        throw OutputError("cannot create the lock file '" + path_.string() + "': " + std::strerror(errno) +
                          "; choose a writable directory with --out DIR (or output.dir)");
      if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
        std::string owner;
        std::ifstream(path_) >> owner;
        ::close(fd_);
        fd_ = -1;
        throw OutputError("another nlgeo run" + (owner.empty() ? std::string() : " (process " + owner + ")") + " is writing into '" +
                          path_.parent_path().string() +
                          "'; wait for it to finish or choose another directory with --out DIR (or output.dir)");
      }
      // The holder before us may have removed the file after we opened it: lock the file that
      // is there now, or two runs would each hold a lock on a different file.
      struct stat held {
      }, now{};
      if (::fstat(fd_, &held) == 0 && ::stat(path_.c_str(), &now) == 0 && held.st_ino == now.st_ino && held.st_dev == now.st_dev) {
        const std::string pid = std::to_string(::getpid()) + "\n";
        if (::ftruncate(fd_, 0) == 0) {
          const ssize_t written = ::write(fd_, pid.data(), pid.size());  // the pid is only for the message
          (void)written;
        }
        return;
      }
      ::close(fd_);
      fd_ = -1;
    }
    throw OutputError("cannot lock '" + path_.parent_path().string() +
                      "': other runs keep replacing its lock; choose another directory with --out DIR (or output.dir)");
  }
  ~DirectoryLock() {
    if (fd_ < 0) return;
    ::unlink(path_.c_str());  // while still held: the next run creates a fresh one
    ::close(fd_);
  }
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;

 private:
  fs::path path_;
  int fd_ = -1;
};

namespace {

/// Refuses an output directory that holds one of the run's inputs: the results would be mixed
/// with them, and the clean-up of stale frames (solution_*.vti or .vtp, report.json) could remove a
/// file of the user's.
void refuse_input_directory(const fs::path& dir, const std::vector<fs::path>& inputs) {
  std::error_code ec;
  for (const fs::path& input : inputs) {
    if (input.empty() || !fs::exists(dir, ec)) continue;
    const fs::path parent = fs::absolute(input, ec).parent_path();
    if (fs::equivalent(parent, dir, ec))
      throw OutputError("the output directory '" + dir.string() + "' is the directory of the run's input '" + input.filename().string() +
                        "': the results would be mixed with the inputs, and stale results there removed; choose another directory with "
                        "--out DIR (or output.dir)");
  }
}

}  // namespace

OutputStaging::OutputStaging(fs::path dir, const std::vector<fs::path>& inputs) : dir_(std::move(dir)) {
  std::error_code ec;
  if (dir_.empty()) throw OutputError("the output directory is empty; pass --out DIR or set output.dir");
  // The highest directory this run creates (removed again, with what it made below it, when
  // the run fails), and no existing file in the way.
  for (fs::path p = dir_; !p.empty(); p = p.parent_path()) {
    if (fs::exists(p, ec)) {
      if (!fs::is_directory(p, ec))
        throw OutputError("the output directory '" + dir_.string() + "' cannot be made: '" + p.string() +
                          "' is an existing file, not a directory; choose another directory with --out DIR (or output.dir)");
      break;
    }
    first_created_ = p;
    if (p == p.parent_path()) break;
  }
  refuse_input_directory(dir_, inputs);
  created_ = fs::create_directories(dir_, ec);
  if (ec || !fs::is_directory(dir_))
    throw OutputError("cannot create the output directory '" + dir_.string() + "'" + (ec ? ": " + ec.message() : std::string()) +
                      "; choose a writable directory with --out DIR (or output.dir)");
  try {
    lock_ = std::make_unique<DirectoryLock>(dir_ / ".nlgeo-lock");
  } catch (...) {
    remove_created();
    throw;
  }
  // Holding the lock, no other run writes here: another staging directory is a killed run's
  // (SIGKILL, or mpirun ending its ranks), and goes.
  for (const auto& entry : fs::directory_iterator(dir_, ec))
    if (entry.path().filename().string().rfind(".nlgeo-partial-", 0) == 0) fs::remove_all(entry.path(), ec);
  staging_ = dir_ / (".nlgeo-partial-" + std::to_string(::getpid()));
  fs::remove_all(staging_, ec);
  fs::create_directory(staging_, ec);
  if (ec)
    throw OutputError("cannot write into the output directory '" + dir_.string() + "': " + ec.message() +
                      "; choose a writable directory with --out DIR (or output.dir)");
  // Directories can be listable but not writable: prove a file can be created.
  const fs::path probe = staging_ / "probe";
  {
    std::ofstream out(probe);
    if (!out)
      throw OutputError("cannot write files in '" + dir_.string() + "'; choose a writable directory with --out DIR (or output.dir)");
  }
  fs::remove(probe, ec);
}

OutputStaging::~OutputStaging() {
  std::error_code ec;
  fs::remove_all(staging_, ec);  // empty after a commit
  lock_.reset();
  if (!committed_) remove_created();
}

fs::path OutputStaging::path(const std::string& name) {
  names_.push_back(name);
  return staging_ / name;
}

void OutputStaging::commit(const std::string& report_name) {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir_, ec)) {
    const std::string name = entry.path().filename().string();
    const auto ext = entry.path().extension();
    const bool vtk = ext == ".vti" || ext == ".vtp" || ext == ".pvti" || ext == ".pvtp";  // pieces: stem_pR.vti
    const bool ours = name == "report.json" || name == "solution.pvd" ||
                      (vtk && (entry.path().stem() == "solution" || entry.path().stem() == "geometry" || name.rfind("solution_", 0) == 0 ||
                               name.rfind("geometry_p", 0) == 0));
    if (ours && std::find(names_.begin(), names_.end(), name) == names_.end()) fs::remove(entry.path(), ec);
  }
  std::vector<std::string> order = names_;
  std::stable_partition(order.begin(), order.end(), [&](const std::string& n) { return n != report_name; });
  for (const std::string& name : order) {
    fs::rename(staging_ / name, dir_ / name, ec);
    if (ec) throw OutputError("cannot move '" + name + "' into '" + dir_.string() + "': " + ec.message());
  }
  committed_ = true;
}

std::uintmax_t OutputStaging::available_bytes() const {
  std::error_code ec;
  const fs::space_info space = fs::space(dir_, ec);
  return ec ? std::numeric_limits<std::uintmax_t>::max() : space.available;
}

void OutputStaging::remove_created() {
  if (!created_ || first_created_.empty()) return;
  std::error_code ec;
  for (fs::path p = dir_;; p = p.parent_path()) {
    if (!fs::is_empty(p, ec) || !fs::remove(p, ec)) return;
    if (p == first_created_ || p == p.parent_path()) return;
  }
}

void refuse_frames_beyond_disk(const System& sys, bool points, double dt, double t_end, int output_every,
                               const std::vector<DenseArray>& static_arrays, bool solution, bool error, std::uintmax_t available,
                               const fs::path& dir) {
  if (!(dt > 0.0)) return;
  const double steps = std::ceil(t_end / dt);
  const double frames = 2.0 + (output_every > 0 ? std::floor(steps / output_every) : 0.0);
  // A frame holds a value per box node (vti) or per point plus its position (vtp).
  const auto nodes = static_cast<double>(points ? sys.global_size() : sys.points.nodes.grid.node_count());
  double per_node = 8.0 * ((solution ? 1.0 : 0.0) + (error ? 1.0 : 0.0)) + (points ? 24.0 + 8.0 : 0.0);
  for (const DenseArray& a : static_arrays) per_node += a.components * (a.kind == DenseArray::Kind::Float64 ? 8.0 : 4.0);
  const double bytes = frames * (nodes * per_node + 4096.0);
  if (bytes <= 0.95 * static_cast<double>(available)) return;
  const double fitting = std::max(1.0, 0.5 * static_cast<double>(available) / (nodes * per_node + 4096.0) - 2.0);
  const double every = std::ceil(steps / fitting);
  auto whole = [](double v) { return v < 1e15 ? std::to_string(static_cast<long long>(v)) : short_number(v); };
  throw OutputError(
      "the transient run would write " + whole(frames) + " frames of " + short_number((nodes * per_node + 4096.0) / 1e6) + " MB each (" +
      short_number(bytes / 1e9) + " GB), but the disk of '" + dir.string() + "' has " + short_number(static_cast<double>(available) / 1e9) +
      " GB free; write fewer frames (time.output_every = " + whole(every) + " or more fills at most half of it), or free space");
}

}  // namespace nlgeo::app
