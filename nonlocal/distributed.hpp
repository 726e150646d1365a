// MPI runs: the same scene on P processes (`mpirun -n P nlgeo solve SCENE`), through PETSc.
//
// The points (sorted by linear grid index, x fastest) are split into P slabs of whole z-planes,
// each holding about N / P points, so a slab is one contiguous range of point indices. Each rank
// owns its slab's rows of every linear solve: PETSc's KSP runs conjugate gradients on a shell
// matrix whose product scatters the planes within the horizon (halo_planes) from their owners
// and applies the matrix-free operator to the slab's rows only (StencilOperator::apply_rows), and
// the preconditioner is PETSc's or hypre's (BoomerAMG on the surrogate, or Jacobi). PETSc
// options pass through (-ksp_monitor, -log_view, -pc_type). With a distributed build
// (build_system with the session's collective(), System::part) each rank builds only its slab
// and halo and a solve returns the rank's window; with a replicated one every rank builds the
// whole System and receives every solve's whole solution. docs/design.md section 10 says which
// runs are which.
//
// The code that includes PETSc and MPI is in the PETSc module (nonlocal/petsc/petsc_module.hpp): a
// build without PETSc has this API, and start() throws the fix.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlgeo/nonlocal/collective.hpp>
#include <nlgeo/nonlocal/solver.hpp>

namespace nlgeo {

namespace detail {
class MpiBackend;
}

/// Whether an MPI launcher started this process: Open MPI (OMPI_COMM_WORLD_SIZE), MPICH and
/// Hydra (PMI_SIZE), or PMIx (PMIX_RANK).
bool launched_by_mpi();

/// Where each of `ranks` slabs begins among the points: ranks + 1 indices, 0 first and n last,
/// each cut at the first point of a z-plane, the k-th nearest to k n / ranks. A slab is empty
/// when the grid has fewer z-planes with points than ranks. @throw ParameterError for ranks < 1.
std::vector<std::size_t> slab_starts(const PointSet& points, int ranks);

/// Where each of `ranks` slabs of z-planes begins, from the points per plane (estimates will
/// do): ranks + 1 planes, 0 first and the plane count last, each cut at the plane nearest to
/// k / ranks of the points, every slab holding at least one plane with points.
/// @throw ParameterError when fewer planes than ranks hold points (the fix: fewer ranks).
std::vector<int> plane_cuts(const std::vector<double>& points_per_plane, int ranks);

/// Where each of `ranks` slabs begins, in world z, before any point exists: every z-plane of
/// `grid` sampled with `inside` on a lattice of at most 64 × 64 nodes, the estimated counts cut
/// by plane_cuts, each cut midway between two planes. ranks + 1 values, −∞ first and +∞ last;
/// the same on every rank without communication (a mesh run cuts its distance band with it,
/// before the system's grid exists). @throw ParameterError as plane_cuts.
std::vector<double> estimate_z_cuts(const UniformGrid& grid, const std::function<bool(const Vec3&)>& inside, int ranks);

/// How many z-planes a row's horizon reaches on either side: max |o_z| over the stencil.
int halo_planes(const Stencil& stencil);

/// This process's part in an MPI run: started once by the program, finished once at its end.
class MpiSession {
 public:
  /// Starts MPI and PETSc with PETSc options in PETSc's syntax ({"-ksp_monitor"}); a second call
  /// returns the same session (its options ignored).
  /// @throw ParameterError when nlgeo was built without PETSc or its module did not load (the
  ///        message says how to fix it); ConvergenceError when PETSc fails to start.
  static MpiSession& start(const std::vector<std::string>& petsc_options);
  /// The started session, or nullptr.
  static MpiSession* current();
  /// Ends the run and finalises PETSc and MPI (-log_view prints here); nothing when not started.
  /// Call it once, on every rank, with the process's exit code. The ranks agree once whether all
  /// got as far as the first collective solve (slab_solver): a rank that failed before it meets
  /// its peers there, and they stop with an error naming it instead of waiting for it. A rank
  /// that fails after that point aborts every rank with its code (MPI_Abort): no rank waits
  /// forever in a collective call its failed peer will never make.
  static void finish(int exit_code);
  /// Before a failed process prints its error: the ranks' agreement, if it has not happened yet,
  /// made now with the exit code (every rank must call it, failed or not). Returns rank 0's exit
  /// code at the agreement, so that the other ranks can leave an error rank 0 reports too to
  /// rank 0; nothing without MPI, or when the ranks agreed earlier (the peers cannot be asked).
  static std::optional<int> settle(int exit_code);

  /// This process's rank in PETSC_COMM_WORLD.
  int rank() const;
  /// Number of ranks of the run.
  int size() const;
  /// The linear solves of `sys` on all ranks (SolverOptions::linear_solver). `choice`: jacobi →
  /// PETSc's Jacobi; multigrid and amg-surrogate → BoomerAMG on the multigrid's 7-point
  /// surrogate (the geometric cycle runs on one process only); amg → BoomerAMG on M. Every rank
  /// must call it with the same system, which must outlive the solver.
  /// @throw Error when another rank failed before its own call (its message says why).
  std::shared_ptr<LinearSolver> slab_solver(const System& sys, PreconditionerChoice choice);
  /// Σ of one value over the ranks (collective: every rank must call it).
  double sum(double value) const;
  /// Max of one value over the ranks (collective: every rank must call it).
  double max(double value) const;
  /// The ranks' collective calls, for a distributed build (build_system). The first collective
  /// call of the run, as slab_solver: the ranks agree here.
  /// @throw Error when another rank failed before its own call.
  std::shared_ptr<const Collective> collective();

  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;

 private:
  explicit MpiSession(std::unique_ptr<detail::MpiBackend> backend);
  /// The ranks' one agreement (finish's documentation): whether every rank is ok.
  bool agree(bool ok, int code = 0);
  std::unique_ptr<detail::MpiBackend> backend_;
  bool agreed_ = false, settled_ = false;
  int rank0_code_ = 0;  // rank 0's exit code at the agreement
};

}  // namespace nlgeo
