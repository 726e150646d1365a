// MPI runs through PETSc: the implementation behind MpiSession (nonlocal/petsc/mpi_backend.hpp), in the
// PETSc module. The linear solves run in PETSc's KSP over the free points, numbered in point
// order and split among the ranks in slabs of whole z-planes (nonlocal/distributed.hpp).
#include <petscksp.h>

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <cstdio>
#include <exception>
#include <memory>
#include <span>
#include <utility>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/detail/parallel.hpp>
#include <nlgeo/nonlocal/detail/system_matrix.hpp>
#include <nlgeo/nonlocal/distributed.hpp>
#include <nlgeo/nonlocal/petsc/mpi_backend.hpp>
#include <nlgeo/nonlocal/petsc/petsc_support.hpp>
#include <nlgeo/nonlocal/stencil_operator.hpp>

namespace nlgeo {

namespace {

using detail::for_each;
using Vector = std::vector<double>;

void check(PetscErrorCode code, const char* what) { detail::check(code, "mpi", what); }

/// The rows of one rank: its slab of points, the points its rows read (the slab and halo_planes
/// z-planes on either side), and the free-point numbers of both.
struct Slab {
  std::size_t first = 0, last = 0;            // owned points
  std::size_t read_first = 0, read_last = 0;  // points the owned rows read
  PetscInt free_first = 0, free_last = 0;     // owned free points (global free numbers)
  PetscInt read_free_first = 0, read_free_last = 0;
  PetscInt window_free_first = 0, window_free_last = 0;  // a distributed system's whole window
};

/// A distributed system's free points numbered as in the whole system: by z-plane (the free
/// points of every plane counted over the ranks), then in point order within a plane, which the
/// window holds whole. Fixed points: −1. `plane_free`: the free points before each plane.
std::vector<PetscInt> global_free_index(const System& sys, MPI_Comm comm, std::vector<PetscInt>& plane_free) {
  const UniformGrid& grid = sys.points.nodes.grid;
  const std::int64_t plane = static_cast<std::int64_t>(grid.dims[0]) * grid.dims[1];
  const std::vector<std::int64_t>& nodes = sys.points.nodes.nodes;
  std::vector<PetscInt> mine(static_cast<std::size_t>(grid.dims[2]), 0);
  for (std::size_t a = sys.part.owned_begin; a < sys.part.owned_end; ++a)
    if (!sys.fixed[a]) ++mine[static_cast<std::size_t>(nodes[a] / plane)];
  std::vector<PetscInt> all(mine.size(), 0);
  MPI_Allreduce(mine.data(), all.data(), static_cast<int>(all.size()), MPIU_INT, MPI_SUM, comm);
  plane_free.assign(all.size() + 1, 0);
  for (std::size_t k = 0; k < all.size(); ++k) plane_free[k + 1] = plane_free[k] + all[k];
  std::vector<PetscInt> index(sys.size(), -1);
  std::int64_t current = -1;
  PetscInt next = 0;
  for (std::size_t a = 0; a < sys.size(); ++a) {
    if (nodes[a] / plane != current) {
      current = nodes[a] / plane;
      next = plane_free[static_cast<std::size_t>(current)];
    }
    if (!sys.fixed[a]) index[a] = next++;
  }
  return index;
}

/// The slab of a distributed system: its owned points, the points its rows read (the stencil's
/// planes on either side), and its whole window (the build's halo, which a solve's result fills).
Slab distributed_slab(const System& sys, const std::vector<PetscInt>& plane_free, int rank) {
  const PointPart& part = sys.part;
  const auto r = static_cast<std::size_t>(rank);
  const int planes = sys.points.nodes.grid.dims[2], reach = halo_planes(sys.stencil);
  const std::int64_t plane = static_cast<std::int64_t>(sys.points.nodes.grid.dims[0]) * sys.points.nodes.grid.dims[1];
  const std::vector<std::int64_t>& nodes = sys.points.nodes.nodes;
  auto first_in = [&](int k) { return static_cast<std::size_t>(std::lower_bound(nodes.begin(), nodes.end(), k * plane) - nodes.begin()); };
  const int k0 = part.plane_cuts[r], k1 = part.plane_cuts[r + 1];
  const int r0 = std::max(0, k0 - reach), r1 = std::min(planes, k1 + reach);
  Slab s;
  s.first = part.owned_begin;
  s.last = part.owned_end;
  s.read_first = first_in(r0);
  s.read_last = first_in(r1);
  s.free_first = plane_free[static_cast<std::size_t>(k0)];
  s.free_last = plane_free[static_cast<std::size_t>(k1)];
  s.read_free_first = plane_free[static_cast<std::size_t>(r0)];
  s.read_free_last = plane_free[static_cast<std::size_t>(r1)];
  s.window_free_first = plane_free[static_cast<std::size_t>(std::max(0, k0 - part.halo))];
  s.window_free_last = plane_free[static_cast<std::size_t>(std::min(planes, k1 + part.halo))];
  return s;
}

Slab slab_of(const System& sys, const std::vector<PetscInt>& index, int rank, int size) {
  const std::vector<std::size_t> starts = slab_starts(sys.points, size);
  const std::vector<std::int64_t>& nodes = sys.points.nodes.nodes;
  const std::int64_t plane = static_cast<std::int64_t>(sys.points.nodes.grid.dims[0]) * sys.points.nodes.grid.dims[1];
  const std::int64_t halo = halo_planes(sys.stencil);
  Slab s;
  s.first = starts[static_cast<std::size_t>(rank)];
  s.last = starts[static_cast<std::size_t>(rank) + 1];
  s.read_first = s.first;
  s.read_last = s.last;
  if (s.first < s.last) {
    const std::int64_t z0 = nodes[s.first] / plane - halo, z1 = nodes[s.last - 1] / plane + halo + 1;
    s.read_first = static_cast<std::size_t>(std::lower_bound(nodes.begin(), nodes.end(), z0 * plane) - nodes.begin());
    s.read_last = static_cast<std::size_t>(std::lower_bound(nodes.begin(), nodes.end(), z1 * plane) - nodes.begin());
  }
  auto free_before = [&](std::size_t a) {  // free points before point a: the last free one's number + 1
    for (std::size_t b = a; b-- > 0;)
      if (index[b] >= 0) return index[b] + 1;
    return PetscInt{0};
  };
  s.free_first = free_before(s.first);
  s.free_last = free_before(s.last);
  s.read_free_first = free_before(s.read_first);
  s.read_free_last = free_before(s.read_last);
  return s;
}

/// KSP (CG) on a shell matrix of the free points, each rank applying its slab's rows.
class SlabSolver final : public LinearSolver {
 public:
  SlabSolver(const System& sys, PreconditionerChoice choice, MPI_Comm comm) : sys_(sys), choice_(choice), comm_(comm) {
    int rank = 0, size = 1;
    MPI_Comm_rank(comm, &rank);
    MPI_Comm_size(comm, &size);
    if (sys.part.distributed()) {
      if (choice == PreconditionerChoice::amg)
        throw ParameterError(
            "preconditioner = \"amg\" (BoomerAMG on the whole matrix M) needs the replicated build; use multigrid "
            "(BoomerAMG on the surrogate) or jacobi with a distributed build");
      std::vector<PetscInt> plane_free;
      index_ = global_free_index(sys, comm, plane_free);
      free_count_ = plane_free.back();
      slab_ = distributed_slab(sys, plane_free, rank);
    } else {
      index_ = detail::free_index(sys, free_count_);
      slab_ = slab_of(sys, index_, rank, size);
    }
    const PetscInt owned = slab_.free_last - slab_.free_first, read = slab_.read_free_last - slab_.read_free_first;
    check(VecCreateMPI(comm, owned, free_count_, &x_), "VecCreateMPI");
    check(VecDuplicate(x_, &b_), "VecDuplicate");
    check(VecCreateSeq(PETSC_COMM_SELF, read, &read_), "VecCreateSeq");
    IS from = nullptr;
    check(ISCreateStride(PETSC_COMM_SELF, read, slab_.read_free_first, 1, &from), "ISCreateStride");
    check(VecScatterCreate(x_, from, read_, nullptr, &halo_), "VecScatterCreate (halo)");
    ISDestroy(&from);
    if (sys.part.distributed()) {  // a solve's result fills the whole window
      const PetscInt window = slab_.window_free_last - slab_.window_free_first;
      check(VecCreateSeq(PETSC_COMM_SELF, window, &all_), "VecCreateSeq");
      check(ISCreateStride(PETSC_COMM_SELF, window, slab_.window_free_first, 1, &from), "ISCreateStride");
      check(VecScatterCreate(x_, from, all_, nullptr, &gather_), "VecScatterCreate (window)");
      ISDestroy(&from);
    } else {
      check(VecScatterCreateToAll(x_, &gather_, &all_), "VecScatterCreateToAll");
    }
    check(MatCreateShell(comm, owned, owned, free_count_, free_count_, this, &shell_), "MatCreateShell");
    check(MatShellSetOperation(shell_, MATOP_MULT, reinterpret_cast<void (*)()>(&SlabSolver::mult)), "MatShellSetOperation");
    check(MatShellSetOperation(shell_, MATOP_GET_DIAGONAL, reinterpret_cast<void (*)()>(&SlabSolver::diagonal)), "MatShellSetOperation");
    check(MatSetOption(shell_, MAT_SYMMETRIC, PETSC_TRUE), "MatSetOption");
    work_.assign(sys.size(), 0.0);
    halo_bytes_ = 8.0 * static_cast<double>(read - owned);
  }
  SlabSolver(const SlabSolver&) = delete;
  SlabSolver& operator=(const SlabSolver&) = delete;
  ~SlabSolver() override {
    KSPDestroy(&ksp_);
    MatDestroy(&pmat_);
    MatDestroy(&shell_);
    VecScatterDestroy(&halo_);
    VecScatterDestroy(&gather_);
    VecDestroy(&all_);
    VecDestroy(&read_);
    VecDestroy(&b_);
    VecDestroy(&x_);
  }

  LinearSolveResult solve(const System& sys, const LinearSystem& m, const Vector& b, Vector& x, const SolverOptions& options) override {
    if (&sys != &sys_) throw ParameterError("mpi: a slab solver solves the system it was made for");
    LinearSolveResult result;
    result.setup_seconds = set_up(m);
    fill_owned(b_, [&](std::size_t a) { return sys.points.volume[a] * b[a]; });
    if (m.project) {
      PetscScalar total = 0.0;
      check(VecSum(b_, &total), "VecSum");
      check(VecShift(b_, -total / static_cast<double>(free_count_)), "VecShift");
    }
    fill_owned(x_, [&](std::size_t a) { return x[a]; });
    PetscReal norm_b = 0.0;
    check(VecNorm(b_, NORM_2, &norm_b), "VecNorm");
    if (norm_b == 0.0) {
      std::fill(x.begin(), x.end(), 0.0);
      result.converged = true;
      return result;
    }
    const int max_it = options.max_iterations > 0 ? options.max_iterations : 20000;
    check(KSPSetTolerances(ksp_, options.tolerance, 0.0, PETSC_DEFAULT, max_it), "KSPSetTolerances");
    watching_ = &options;
    norm_b_ = norm_b;
    const PetscErrorCode solved = KSPSolve(ksp_, b_, x_);
    watching_ = nullptr;
    if (interrupted_) std::rethrow_exception(std::exchange(interrupted_, nullptr));  // the progress hook's (Ctrl-C)
    check(solved, "KSPSolve");
    KSPConvergedReason reason{};
    PetscInt its = 0;
    PetscReal rnorm = 0.0;
    KSPGetConvergedReason(ksp_, &reason);
    KSPGetIterationNumber(ksp_, &its);
    KSPGetResidualNorm(ksp_, &rnorm);
    result.iterations = static_cast<int>(its);
    result.residual = rnorm / norm_b;
    result.converged = reason > 0;
    result.breakdown = reason == KSP_DIVERGED_INDEFINITE_MAT || reason == KSP_DIVERGED_BREAKDOWN || reason == KSP_DIVERGED_INDEFINITE_PC;
    gather(x);
    return result;
  }

  double halo_bytes() const override { return halo_bytes_; }

  std::string method() const override {
    PC pc = nullptr;
    KSPType kt = nullptr;
    PCType pt = nullptr;
    if (ksp_ != nullptr) {
      KSPGetType(ksp_, &kt);
      KSPGetPC(ksp_, &pc);
      PCGetType(pc, &pt);
    }
    return std::string("ksp-") + (kt != nullptr ? kt : "cg") + " + " + (pt != nullptr ? pt : "?");
  }

 private:
  /// x's owned free entries from f(point).
  template <class F>
  void fill_owned(Vec v, F&& f) const {
    PetscScalar* out = nullptr;
    check(VecGetArray(v, &out), "VecGetArray");
    for_each(slab_.last - slab_.first, [&](std::size_t k) {
      const std::size_t a = slab_.first + k;
      if (index_[a] >= 0) out[index_[a] - slab_.free_first] = f(a);
    });
    check(VecRestoreArray(v, &out), "VecRestoreArray");
  }

  /// Every rank receives the whole solution (a distributed system: its window's), fixed entries 0.
  void gather(Vector& x) const {
    if (sys_.part.distributed()) {
      check(VecScatterBegin(gather_, x_, all_, INSERT_VALUES, SCATTER_FORWARD), "VecScatterBegin");
      check(VecScatterEnd(gather_, x_, all_, INSERT_VALUES, SCATTER_FORWARD), "VecScatterEnd");
      const PetscScalar* w = nullptr;
      check(VecGetArrayRead(all_, &w), "VecGetArrayRead");
      x.resize(sys_.size());
      for_each(sys_.size(), [&](std::size_t a) { x[a] = index_[a] >= 0 ? w[index_[a] - slab_.window_free_first] : 0.0; });
      check(VecRestoreArrayRead(all_, &w), "VecRestoreArrayRead");
      return;
    }
    check(VecScatterBegin(gather_, x_, all_, INSERT_VALUES, SCATTER_FORWARD), "VecScatterBegin");
    check(VecScatterEnd(gather_, x_, all_, INSERT_VALUES, SCATTER_FORWARD), "VecScatterEnd");
    const PetscScalar* all = nullptr;
    check(VecGetArrayRead(all_, &all), "VecGetArrayRead");
    x.resize(sys_.size());
    for_each(sys_.size(), [&](std::size_t a) { x[a] = index_[a] >= 0 ? all[index_[a]] : 0.0; });
    check(VecRestoreArrayRead(all_, &all), "VecRestoreArrayRead");
  }

  /// The KSP for (σ, τ, D), reused while they stay the same; returns the set-up's seconds.
  double set_up(const LinearSystem& m) {
    // The same decision on every rank: D may change on some ranks' rows only.
    int same = ksp_ != nullptr && m.sigma == sigma_ && m.tau == tau_ && *m.diag == diag_ && m.project == project_ ? 1 : 0, all_same = 0;
    MPI_Allreduce(&same, &all_same, 1, MPI_INT, MPI_MIN, comm_);
    if (all_same == 1) return 0.0;
    const auto start = std::chrono::steady_clock::now();
    sigma_ = m.sigma;
    tau_ = m.tau;
    diag_ = *m.diag;
    project_ = m.project;
    KSPDestroy(&ksp_);
    MatDestroy(&pmat_);
    MatNullSpace constants = nullptr;
    if (m.project) check(MatNullSpaceCreate(comm_, PETSC_TRUE, 0, nullptr, &constants), "MatNullSpaceCreate");
    check(MatSetNullSpace(shell_, constants), "MatSetNullSpace");
    MatNullSpaceDestroy(&constants);
    check(KSPCreate(comm_, &ksp_), "KSPCreate");
    check(KSPSetType(ksp_, KSPCG), "KSPSetType");
    check(KSPSetNormType(ksp_, KSP_NORM_UNPRECONDITIONED), "KSPSetNormType");  // ‖r‖ / ‖V b‖, as the built-in CG
    check(KSPSetInitialGuessNonzero(ksp_, PETSC_TRUE), "KSPSetInitialGuessNonzero");
    PC pc = nullptr;
    check(KSPGetPC(ksp_, &pc), "KSPGetPC");
    if (choice_ == PreconditionerChoice::jacobi) {
      check(KSPSetOperators(ksp_, shell_, shell_), "KSPSetOperators");
      check(PCSetType(pc, PCJACOBI), "PCSetType");
    } else {
      assemble_preconditioner_matrix();
      check(KSPSetOperators(ksp_, shell_, pmat_), "KSPSetOperators");
      check(PCSetType(pc, PCHYPRE), "PCSetType");
      check(PCHYPRESetType(pc, "boomeramg"), "PCHYPRESetType");
    }
    check(KSPMonitorSet(ksp_, &SlabSolver::monitor, this, nullptr), "KSPMonitorSet");
    check(KSPSetFromOptions(ksp_), "KSPSetFromOptions");  // -ksp_*, -pc_* on the command line win
    check(KSPSetUp(ksp_), "KSPSetUp");
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }

  /// BoomerAMG's matrix, the owned rows: the surrogate (multigrid, amg-surrogate) or M (amg).
  void assemble_preconditioner_matrix() {
    detail::Csr csr;
    if (choice_ == PreconditionerChoice::amg) {
      const detail::Csr all = detail::full_matrix(sys_, sigma_, tau_, diag_);
      const auto r0 = static_cast<std::size_t>(slab_.free_first), r1 = static_cast<std::size_t>(slab_.free_last);
      const auto e0 = static_cast<std::size_t>(all.begin[r0]), e1 = static_cast<std::size_t>(all.begin[r1]);
      csr.column.assign(all.column.begin() + static_cast<std::ptrdiff_t>(e0), all.column.begin() + static_cast<std::ptrdiff_t>(e1));
      csr.value.assign(all.value.begin() + static_cast<std::ptrdiff_t>(e0), all.value.begin() + static_cast<std::ptrdiff_t>(e1));
      for (std::size_t r = r0; r <= r1; ++r) csr.begin.push_back(all.begin[r] - all.begin[r0]);
    } else {
      csr = detail::surrogate_matrix(sys_, sigma_, tau_, diag_, index_, slab_.first, slab_.last);
    }
    const PetscInt owned = slab_.free_last - slab_.free_first;
    // MatCreateMPIAIJWithArrays copies the arrays.
    check(MatCreateMPIAIJWithArrays(comm_, owned, owned, free_count_, free_count_, csr.begin.data(), csr.column.data(), csr.value.data(),
                                    &pmat_),
          "MatCreateMPIAIJWithArrays");
    check(MatSetOption(pmat_, MAT_SYMMETRIC, PETSC_TRUE), "MatSetOption");
    shift_if_singular();
  }

  /// A pure Neumann surrogate (σ = 0, no Robin diagonal, no fixed values) is singular: a shift
  /// of 10⁻¹⁰ of its largest diagonal keeps BoomerAMG's coarsest elimination regular.
  void shift_if_singular() {
    int regular = sigma_ > 0.0 || sys_.fixed_count > 0 || std::any_of(diag_.begin(), diag_.end(), [](double d) { return d > 0.0; }) ? 1 : 0;
    int any_regular = 0;  // D is a distributed system's rows: every rank decides alike
    MPI_Allreduce(&regular, &any_regular, 1, MPI_INT, MPI_MAX, comm_);
    if (any_regular == 1) return;
    Vec d = nullptr;
    check(MatCreateVecs(pmat_, &d, nullptr), "MatCreateVecs");
    check(MatGetDiagonal(pmat_, d), "MatGetDiagonal");
    PetscReal top = 0.0;
    check(VecNorm(d, NORM_INFINITY, &top), "VecNorm");
    VecDestroy(&d);
    check(MatShift(pmat_, 1e-10 * top), "MatShift");
  }

  /// out = M in on the owned rows: the halo planes scattered in, the slab's rows applied.
  PetscErrorCode multiply(Vec in, Vec out) {
    PetscCall(VecScatterBegin(halo_, in, read_, INSERT_VALUES, SCATTER_FORWARD));
    PetscCall(VecScatterEnd(halo_, in, read_, INSERT_VALUES, SCATTER_FORWARD));
    const PetscScalar* r = nullptr;
    PetscCall(VecGetArrayRead(read_, &r));
    for_each(slab_.read_last - slab_.read_first, [&](std::size_t k) {
      const std::size_t a = slab_.read_first + k;
      work_[a] = index_[a] >= 0 ? r[index_[a] - slab_.read_free_first] : 0.0;  // fixed: 0 (M leaves them out)
    });
    PetscCall(VecRestoreArrayRead(read_, &r));
    sys_.op->apply_rows(work_, lx_, slab_.first, slab_.last);
    const auto& v = sys_.points.volume;
    fill_owned(out, [&](std::size_t a) { return v[a] * (sigma_ * work_[a] + tau_ * (-lx_[a] + diag_[a] * work_[a])); });
    return 0;
  }

  PetscErrorCode get_diagonal(Vec out) {
    const auto& v = sys_.points.volume;
    const Vector& ldiag = sys_.op->diagonal();
    fill_owned(out, [&](std::size_t a) { return v[a] * (sigma_ + tau_ * (-ldiag[a] + diag_[a])); });
    return 0;
  }

  /// PETSc's callbacks: nlgeo errors become PETSc errors (no exception crosses PETSc).
  static PetscErrorCode mult(Mat a, Vec in, Vec out) {
    SlabSolver* self = nullptr;
    PetscCall(MatShellGetContext(a, &self));
    try {
      return self->multiply(in, out);
    } catch (const std::exception& e) {
      SETERRQ(PETSC_COMM_SELF, PETSC_ERR_LIB, "%s", e.what());
    }
  }
  /// Each iteration to the solve's progress hook, whose exception (an interruption) is kept and
  /// rethrown after KSPSolve.
  static PetscErrorCode monitor(KSP, PetscInt iteration, PetscReal rnorm, void* context) {
    auto* self = static_cast<SlabSolver*>(context);
    if (iteration == 0 || self->watching_ == nullptr || !self->watching_->progress) return 0;
    try {
      detail::report_iteration(*self->watching_, static_cast<int>(iteration), rnorm / self->norm_b_);
    } catch (...) {
      self->interrupted_ = std::current_exception();
      SETERRQ(PETSC_COMM_SELF, PETSC_ERR_USER, "interrupted");
    }
    return 0;
  }
  static PetscErrorCode diagonal(Mat a, Vec out) {
    SlabSolver* self = nullptr;
    PetscCall(MatShellGetContext(a, &self));
    try {
      return self->get_diagonal(out);
    } catch (const std::exception& e) {
      SETERRQ(PETSC_COMM_SELF, PETSC_ERR_LIB, "%s", e.what());
    }
  }

  const System& sys_;
  const PreconditionerChoice choice_;
  MPI_Comm comm_;
  std::vector<PetscInt> index_;  // free number per point (−1: fixed)
  PetscInt free_count_ = 0;
  Slab slab_;
  Vec x_ = nullptr, b_ = nullptr, read_ = nullptr, all_ = nullptr;
  VecScatter halo_ = nullptr, gather_ = nullptr;
  Mat shell_ = nullptr, pmat_ = nullptr;
  KSP ksp_ = nullptr;
  double sigma_ = 0.0, tau_ = 1.0;
  bool project_ = false;
  Vector diag_, work_, lx_;
  double halo_bytes_ = 0.0;
  const SolverOptions* watching_ = nullptr;  // the running solve's options
  double norm_b_ = 1.0;
  std::exception_ptr interrupted_;
};

/// The ranks' collective calls (nonlocal/collective.hpp). Small sums are gathered and added in
/// rank order, so every rank gets the same bits whatever MPI's reduction tree; longer spans (the
/// per-plane counts, integers) go through MPI_Allreduce, exact for integers. The halo exchange
/// is a PETSc scatter of the global point vector into each window, made once per partition.
class PetscCollective final : public Collective {
 public:
  explicit PetscCollective(MPI_Comm comm) : comm_(comm) {
    MPI_Comm_rank(comm, &rank_);
    MPI_Comm_size(comm, &size_);
  }
  ~PetscCollective() override { release(); }
  PetscCollective(const PetscCollective&) = delete;
  PetscCollective& operator=(const PetscCollective&) = delete;

  int rank() const override { return rank_; }
  int size() const override { return size_; }
  void sum(std::span<double> values) const override { reduce(values, MPI_SUM); }
  void max(std::span<double> values) const override { reduce(values, MPI_MAX); }

  void exchange(const PointPart& part, std::span<double> values) const override {
    const Pattern& p = pattern(part, values.size());
    PetscScalar* g = nullptr;
    check(VecGetArray(p.global, &g), "VecGetArray");
    std::copy(values.begin() + static_cast<std::ptrdiff_t>(part.owned_begin), values.begin() + static_cast<std::ptrdiff_t>(part.owned_end),
              g);
    check(VecRestoreArray(p.global, &g), "VecRestoreArray");
    check(VecScatterBegin(p.scatter, p.global, p.window, INSERT_VALUES, SCATTER_FORWARD), "VecScatterBegin");
    check(VecScatterEnd(p.scatter, p.global, p.window, INSERT_VALUES, SCATTER_FORWARD), "VecScatterEnd");
    const PetscScalar* w = nullptr;
    check(VecGetArrayRead(p.window, &w), "VecGetArrayRead");
    std::copy(w, w + values.size(), values.begin());
    check(VecRestoreArrayRead(p.window, &w), "VecRestoreArrayRead");
  }

  std::string broadcast(const std::string& text) const override {
    long long length = static_cast<long long>(text.size());
    MPI_Bcast(&length, 1, MPI_LONG_LONG, 0, comm_);
    std::string out = rank_ == 0 ? text : std::string(static_cast<std::size_t>(length), '\0');
    MPI_Bcast(out.data(), static_cast<int>(length), MPI_CHAR, 0, comm_);
    return out;
  }
  void barrier() const override { MPI_Barrier(comm_); }

  /// The PETSc objects go before PetscFinalize (a System may still hold this collective).
  void release() {
    PetscBool finalized = PETSC_TRUE;
    PetscFinalized(&finalized);
    for (Pattern& p : patterns_)
      if (!finalized) {
        VecScatterDestroy(&p.scatter);
        VecDestroy(&p.window);
        VecDestroy(&p.global);
      }
    patterns_.clear();
  }

 private:
  struct Pattern {
    std::int64_t first = 0, count = 0;
    std::size_t size = 0, owned_begin = 0, owned_end = 0;
    Vec global = nullptr, window = nullptr;
    VecScatter scatter = nullptr;
  };

  void reduce(std::span<double> values, MPI_Op op) const {
    constexpr std::size_t kGathered = 16;
    if (values.size() > kGathered) {
      MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_DOUBLE, op, comm_);
      return;
    }
    std::vector<double> all(values.size() * static_cast<std::size_t>(size_));
    MPI_Allgather(values.data(), static_cast<int>(values.size()), MPI_DOUBLE, all.data(), static_cast<int>(values.size()), MPI_DOUBLE,
                  comm_);
    for (std::size_t k = 0; k < values.size(); ++k) {
      double acc = all[k];
      for (std::size_t r = 1; r < static_cast<std::size_t>(size_); ++r) {
        const double v = all[r * values.size() + k];
        acc = op == MPI_SUM ? acc + v : std::max(acc, v);
      }
      values[k] = acc;
    }
  }

  const Pattern& pattern(const PointPart& part, std::size_t size) const {
    for (const Pattern& p : patterns_)
      if (p.first == part.global_first && p.count == part.global_count && p.size == size && p.owned_begin == part.owned_begin &&
          p.owned_end == part.owned_end)
        return p;
    Pattern p{part.global_first, part.global_count, size, part.owned_begin, part.owned_end};
    check(
        VecCreateMPI(comm_, static_cast<PetscInt>(part.owned_end - part.owned_begin), static_cast<PetscInt>(part.global_count), &p.global),
        "VecCreateMPI");
    check(VecCreateSeq(PETSC_COMM_SELF, static_cast<PetscInt>(size), &p.window), "VecCreateSeq");
    IS from = nullptr;
    check(ISCreateStride(PETSC_COMM_SELF, static_cast<PetscInt>(size), static_cast<PetscInt>(part.global_first), 1, &from),
          "ISCreateStride");
    check(VecScatterCreate(p.global, from, p.window, nullptr, &p.scatter), "VecScatterCreate (point halo)");
    ISDestroy(&from);
    patterns_.push_back(p);
    return patterns_.back();
  }

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  mutable std::vector<Pattern> patterns_;
};

class PetscMpi final : public detail::MpiBackend {
 public:
  explicit PetscMpi(const std::vector<std::string>& options) {
    detail::initialise_petsc(options);
    MPI_Comm_rank(PETSC_COMM_WORLD, &rank_);
    MPI_Comm_size(PETSC_COMM_WORLD, &size_);
  }
  int rank() const override { return rank_; }
  int size() const override { return size_; }
  std::shared_ptr<LinearSolver> slab_solver(const System& sys, PreconditionerChoice choice) override {
    return std::make_shared<SlabSolver>(sys, choice, PETSC_COMM_WORLD);
  }
  std::shared_ptr<const Collective> collective() override {
    if (!collective_) collective_ = std::make_shared<PetscCollective>(PETSC_COMM_WORLD);
    return collective_;
  }
  double sum(double value) const override {
    double out = 0.0;
    MPI_Allreduce(&value, &out, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
    return out;
  }
  double max(double value) const override {
    double out = 0.0;
    MPI_Allreduce(&value, &out, 1, MPI_DOUBLE, MPI_MAX, PETSC_COMM_WORLD);
    return out;
  }
  std::pair<bool, int> all(bool ok, int code) const override {
    int mine[2] = {ok ? 1 : 0, rank_ == 0 ? code : INT_MAX}, every[2] = {0, 0};
    MPI_Allreduce(mine, every, 2, MPI_INT, MPI_MIN, PETSC_COMM_WORLD);
    return {every[0] == 1, every[1]};
  }
  void finalize(int exit_code) override {
    PetscBool done = PETSC_FALSE;
    PetscFinalized(&done);
    if (done) return;
    if (collective_) collective_->release();
    if (exit_code != 0 && size_ > 1) {
      std::fflush(nullptr);
      MPI_Abort(PETSC_COMM_WORLD, exit_code);
    }
    PetscFinalize();
  }

 private:
  int rank_ = 0, size_ = 1;
  std::shared_ptr<PetscCollective> collective_;
};

}  // namespace

}  // namespace nlgeo

nlgeo::detail::MpiBackend* nlgeo_mpi_create(const std::vector<std::string>& options) { return new nlgeo::PetscMpi(options); }
