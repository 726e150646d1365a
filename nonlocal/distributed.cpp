#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/distributed.hpp>
#include <nlgeo/nonlocal/petsc/mpi_backend.hpp>
#include <nlgeo/nonlocal/petsc/petsc_module.hpp>

namespace nlgeo {

namespace {

std::unique_ptr<MpiSession>& session_slot() {
  static std::unique_ptr<MpiSession> session;
  return session;
}

}  // namespace

bool launched_by_mpi() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK"})
    if (std::getenv(name) != nullptr) return true;
  return false;
}

std::vector<std::size_t> slab_starts(const PointSet& points, int ranks) {
  if (ranks < 1) throw ParameterError("slabs for " + std::to_string(ranks) + " ranks: need at least one");
  const std::vector<std::int64_t>& nodes = points.nodes.nodes;
  const std::size_t n = nodes.size();
  const std::int64_t plane = static_cast<std::int64_t>(points.nodes.grid.dims[0]) * points.nodes.grid.dims[1];
  // The first point of every z-plane that holds points, and n.
  std::vector<std::size_t> plane_start;
  for (std::size_t a = 0; a < n; ++a)
    if (a == 0 || nodes[a] / plane != nodes[a - 1] / plane) plane_start.push_back(a);
  plane_start.push_back(n);
  std::vector<std::size_t> starts(static_cast<std::size_t>(ranks) + 1, n);
  starts[0] = 0;
  for (int k = 1; k < ranks; ++k) {
    const double target = static_cast<double>(k) * static_cast<double>(n) / ranks;
    auto it = std::lower_bound(plane_start.begin(), plane_start.end(), static_cast<std::size_t>(target));
    if (it != plane_start.begin() &&
        (it == plane_start.end() || static_cast<double>(*it) - target > target - static_cast<double>(*(it - 1))))
      --it;
    starts[static_cast<std::size_t>(k)] = std::max(starts[static_cast<std::size_t>(k) - 1], *it);
  }
  return starts;
}

std::vector<int> plane_cuts(const std::vector<double>& points_per_plane, int ranks) {
  if (ranks < 1) throw ParameterError("slabs for " + std::to_string(ranks) + " ranks: need at least one");
  const int planes = static_cast<int>(points_per_plane.size());
  std::vector<int> occupied;   // planes with points
  std::vector<double> before;  // points in the planes before each of them
  double total = 0.0;
  for (int k = 0; k < planes; ++k) {
    if (points_per_plane[static_cast<std::size_t>(k)] <= 0.0) continue;
    occupied.push_back(k);
    before.push_back(total);
    total += points_per_plane[static_cast<std::size_t>(k)];
  }
  const auto m = static_cast<int>(occupied.size());
  if (m < ranks)
    throw ParameterError("an MPI run of " + std::to_string(ranks) + " ranks splits the grid into slabs of z-planes, but only " +
                         std::to_string(m) + " planes hold points; run on at most " + std::to_string(std::max(1, m)) + " ranks");
  std::vector<int> cuts(static_cast<std::size_t>(ranks) + 1, planes);
  cuts[0] = 0;
  int previous = 0;  // index into occupied of the last cut
  for (int r = 1; r < ranks; ++r) {
    const double target = total * r / ranks;
    int c = static_cast<int>(std::lower_bound(before.begin(), before.end(), target) - before.begin());
    if (c > 0 && (c == m || before[static_cast<std::size_t>(c)] - target > target - before[static_cast<std::size_t>(c) - 1])) --c;
    c = std::clamp(c, previous + 1, m - (ranks - r));  // every slab keeps an occupied plane
    cuts[static_cast<std::size_t>(r)] = occupied[static_cast<std::size_t>(c)];
    previous = c;
  }
  return cuts;
}

std::vector<double> estimate_z_cuts(const UniformGrid& grid, const std::function<bool(const Vec3&)>& inside, int ranks) {
  const int stride = std::max(1, std::min(grid.dims[0], grid.dims[1]) / 64);
  std::vector<double> per_plane(static_cast<std::size_t>(grid.dims[2]), 0.0);
  tbb::parallel_for(0, grid.dims[2], [&](int k) {
    double count = 0.0;
    for (int j = stride / 2; j < grid.dims[1]; j += stride)
      for (int i = stride / 2; i < grid.dims[0]; i += stride) count += inside(grid.position({i, j, k})) ? 1.0 : 0.0;
    per_plane[static_cast<std::size_t>(k)] = count;
  });
  const std::vector<int> cuts = plane_cuts(per_plane, ranks);
  std::vector<double> z(cuts.size());
  for (std::size_t r = 0; r < cuts.size(); ++r) z[r] = grid.origin[2] + (cuts[r] - 0.5) * grid.spacing;
  z.front() = -HUGE_VAL;
  z.back() = HUGE_VAL;
  return z;
}

int halo_planes(const Stencil& stencil) {
  int reach = 0;
  for (const StencilOffset& o : stencil.offsets) reach = std::max(reach, std::abs(o.offset[2]));
  return reach;
}

MpiSession::MpiSession(std::unique_ptr<detail::MpiBackend> backend) : backend_(std::move(backend)) {}
MpiSession::~MpiSession() = default;

MpiSession& MpiSession::start(const std::vector<std::string>& petsc_options) {
  std::unique_ptr<MpiSession>& slot = session_slot();
  if (slot) return *slot;
  std::string error;
  void* entry = detail::petsc_entry("nlgeo_mpi_create", error);
  if (entry == nullptr) throw ParameterError("MPI runs need PETSc: " + error);
  using Create = detail::MpiBackend* (*)(const std::vector<std::string>&);
  Create create = nullptr;
  std::memcpy(&create, &entry, sizeof create);  // dlsym's object pointer to a function pointer
  slot.reset(new MpiSession(std::unique_ptr<detail::MpiBackend>(create(petsc_options))));
  return *slot;
}

MpiSession* MpiSession::current() { return session_slot().get(); }

bool MpiSession::agree(bool ok, int code) {
  agreed_ = true;
  const auto [every, rank0] = backend_->all(ok, code);
  rank0_code_ = rank0;
  return every;
}

std::optional<int> MpiSession::settle(int exit_code) {
  std::unique_ptr<MpiSession>& slot = session_slot();
  if (!slot || (slot->agreed_ && !slot->settled_)) return std::nullopt;
  if (!slot->agreed_) {
    slot->agree(exit_code == 0, exit_code);
    slot->settled_ = true;
  }
  return slot->rank0_code_;
}

void MpiSession::finish(int exit_code) {
  std::unique_ptr<MpiSession>& slot = session_slot();
  if (!slot) return;
  if (!slot->agreed_) {
    slot->agree(exit_code == 0, exit_code);
    exit_code = 0;  // every rank met the agreement: none is left waiting, no abort needed
  } else if (slot->settled_) {
    exit_code = 0;  // they met it in settle
  }
  slot->backend_->finalize(exit_code);
}

int MpiSession::rank() const { return backend_->rank(); }
int MpiSession::size() const { return backend_->size(); }
std::shared_ptr<LinearSolver> MpiSession::slab_solver(const System& sys, PreconditionerChoice choice) {
  if (!agreed_ && !agree(true)) throw Error("another rank of this MPI run failed before the solve (its error is printed above)");
  return backend_->slab_solver(sys, choice);
}
std::shared_ptr<const Collective> MpiSession::collective() {
  if (!agreed_ && !agree(true)) throw Error("another rank of this MPI run failed before the build (its error is printed above)");
  return backend_->collective();
}
double MpiSession::sum(double value) const { return backend_->sum(value); }
double MpiSession::max(double value) const { return backend_->max(value); }

}  // namespace nlgeo
