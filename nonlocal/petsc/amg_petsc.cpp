// BoomerAMG through PETSc: the implementation behind AmgPreconditioner (nonlocal/petsc/amg_backend.hpp),
// and PETSc's set-up and the matrices the module's files share (nonlocal/petsc/petsc_support.hpp). With
// shared libraries it is part of the module libnlgeo_petsc.so.
#include <algorithm>
#include <cmath>
#include <mutex>
#include <utility>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/detail/parallel.hpp>
#include <nlgeo/nonlocal/petsc/amg_backend.hpp>
#include <nlgeo/nonlocal/petsc/petsc_support.hpp>
#include <nlgeo/nonlocal/solver.hpp>
#include <nlgeo/nonlocal/stencil_operator.hpp>

namespace nlgeo {

namespace detail {

namespace {

using Vector = std::vector<double>;

/// BoomerAMG's settings unless the user set them (PETSC_OPTIONS or the MPI run's command line):
/// HMIS coarsening, ext+i interpolation truncated to 4 entries per row, strong threshold 0.25
/// and one level of aggressive coarsening. Chosen by measurement (`nlgeo bench solve --amg`,
/// ball, h = 1/48, δ = 3h, CG iterations and set-up + solve seconds, full | surrogate): hypre's
/// 3D advice (threshold 0.5, no aggressive coarsening) 12 it 2.35 s | 27 it 0.61 s; threshold
/// 0.25 10 it 1.54 s | 27 it 0.54 s; with agg_nl 1 (this) 14 it 1.15 s | 27 it 0.36 s, and the
/// least memory; Falgout coarsening with classical interpolation (PETSc's defaults) 6 it 1.44 s |
/// 25 it 1.30 s.
constexpr std::pair<const char*, const char*> kBoomerAmgDefaults[] = {
    {"pc_hypre_boomeramg_coarsen_type", "HMIS"},     {"pc_hypre_boomeramg_interp_type", "ext+i"}, {"pc_hypre_boomeramg_P_max", "4"},
    {"pc_hypre_boomeramg_strong_threshold", "0.25"}, {"pc_hypre_boomeramg_agg_nl", "1"},
};

/// The option prefixes the defaults are set for: the single-process preconditioner's and the
/// MPI run's KSP (none).
constexpr const char* kPrefixes[] = {"nlgeo_amg_", ""};

/// Row starts from per-row counts (count[i] in begin[i + 1] on entry).
void prefix_sum(std::vector<PetscInt>& begin) {
  for (std::size_t i = 1; i < begin.size(); ++i) begin[i] += begin[i - 1];
}

}  // namespace

void check(PetscErrorCode code, const char* who, const char* what) {
  if (code != 0) throw ConvergenceError(std::string(who) + ": PETSc failed in " + what + " (PETSc error " + std::to_string(code) + ")");
}

void initialise_petsc(const std::vector<std::string>& options) {
  static std::once_flag once;
  static PetscErrorCode status = 0;
  static std::vector<std::string> args;  // PETSc keeps argv
  static std::vector<char*> argv;
  std::call_once(once, [&] {
    args.push_back("nlgeo");
    args.insert(args.end(), options.begin(), options.end());
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    int argc = static_cast<int>(args.size());
    char** pointer = argv.data();
    PetscBool ready = PETSC_FALSE;
    PetscInitialized(&ready);
    if (!ready) status = PetscInitialize(&argc, &pointer, nullptr, nullptr);
    if (status == 0) status = PetscPushErrorHandler(PetscReturnErrorHandler, nullptr);
    if (status == 0 && !ready) status = PetscPopSignalHandler();
    for (const char* prefix : kPrefixes)
      for (const auto& [name, value] : kBoomerAmgDefaults) {
        const std::string option = std::string("-") + prefix + name;
        PetscBool set = PETSC_FALSE;
        if (status == 0) status = PetscOptionsHasName(nullptr, nullptr, option.c_str(), &set);
        if (status == 0 && !set) status = PetscOptionsSetValue(nullptr, option.c_str(), value);
      }
  });
  check(status, "petsc", "PetscInitialize");
}

std::vector<PetscInt> free_index(const System& sys, PetscInt& count) {
  std::vector<PetscInt> index(sys.size(), -1);
  count = 0;
  for (std::size_t a = 0; a < sys.size(); ++a)
    if (!sys.fixed[a]) index[a] = count++;
  return index;
}

/// M = V (σ + τ (−L + D)) on the free rows and columns, from the operator's assembled L:
/// V_i a_ij is symmetric, so M is.
Csr full_matrix(const System& sys, double sigma, double tau, const Vector& diag) {
  PetscInt m = 0;
  const std::vector<PetscInt> index = free_index(sys, m);
  const SparseRowMatrix l = sys.op->assemble();
  const auto& v = sys.points.volume;
  const Vector& ldiag = sys.op->diagonal();
  const std::int64_t* outer = l.outerIndexPtr();
  const std::int64_t* inner = l.innerIndexPtr();
  const double* a = l.valuePtr();
  Csr out;
  out.begin.assign(static_cast<std::size_t>(m) + 1, 0);
  for_each(sys.size(), [&](std::size_t i) {
    if (index[i] < 0) return;
    PetscInt c = 1;  // the diagonal, present or not
    for (auto k = outer[i]; k < outer[i + 1]; ++k)
      if (index[static_cast<std::size_t>(inner[k])] >= 0 && inner[k] != static_cast<std::int64_t>(i)) ++c;
    out.begin[static_cast<std::size_t>(index[i]) + 1] = c;
  });
  prefix_sum(out.begin);
  out.column.resize(static_cast<std::size_t>(out.begin.back()));
  out.value.resize(out.column.size());
  for_each(sys.size(), [&](std::size_t i) {
    if (index[i] < 0) return;
    auto e = static_cast<std::size_t>(out.begin[static_cast<std::size_t>(index[i])]);
    bool diagonal_done = false;
    auto put_diagonal = [&] {
      out.column[e] = index[i];
      out.value[e++] = v[i] * (sigma + tau * (-ldiag[i] + diag[i]));
      diagonal_done = true;
    };
    for (auto k = outer[i]; k < outer[i + 1]; ++k) {
      const auto j = static_cast<std::size_t>(inner[k]);
      if (j == i || index[j] < 0) continue;
      if (!diagonal_done && j > i) put_diagonal();
      out.column[e] = index[j];
      out.value[e++] = -v[i] * tau * a[k];
    }
    if (!diagonal_done) put_diagonal();
  });
  return out;
}

/// The 7-point (2D: 5, 1D: 3) surrogate of M the geometric multigrid aggregates
/// (MultigridPreconditioner's first level): face weights τ h^(d−2) ½(κ_a + κ_b) min(V_a, V_b)/h^d
/// between point neighbours, a fixed neighbour's weight and V (σ + τ D) on the diagonal.
Csr surrogate_matrix(const System& sys, double sigma, double tau, const Vector& diag, const std::vector<PetscInt>& index, std::size_t first,
                     std::size_t last) {
  // The free rows of first .. last − 1, in order: rows index[a] − row0, row0 the first one's
  // number (free numbers are consecutive along the points, from any start).
  PetscInt row0 = -1, m = 0;
  for (std::size_t a = first; a < last; ++a)
    if (index[a] >= 0) {
      if (row0 < 0) row0 = index[a];
      ++m;
    }
  const ActiveSet& act = sys.points.nodes;
  const int dim = sys.dimension;
  const double h = act.grid.spacing, cell = std::pow(h, dim), face = tau * std::pow(h, dim - 2);
  const auto& v = sys.points.volume;
  const auto& kappa = sys.kappa;
  const auto rows = static_cast<std::size_t>(m);
  constexpr std::size_t kSlots = 7;  // −z, −y, −x, self, +x, +y, +z: ascending linear index
  Csr full;
  full.begin.assign(rows + 1, 0);
  full.column.assign(rows * kSlots, -1);
  full.value.assign(rows * kSlots, 0.0);
  for_each(last - first, [&](std::size_t offset) {
    const std::size_t a = first + offset;
    if (index[a] < 0) return;
    const std::size_t row = static_cast<std::size_t>(index[a] - row0) * kSlots;
    double centre = v[a] * (sigma + tau * diag[a]);
    const Coord c = act.coord(a);
    for (int k = 0; k < dim; ++k)
      for (int side : {-1, 1}) {
        Coord nb = c;
        nb[static_cast<std::size_t>(k)] += side;
        if (nb[static_cast<std::size_t>(k)] < 0 || nb[static_cast<std::size_t>(k)] >= act.grid.dims[static_cast<std::size_t>(k)]) continue;
        const std::int64_t j = act.find_near(nb, a);
        if (j < 0) continue;  // outside Ω: no flux (the Neumann side)
        const auto b = static_cast<std::size_t>(j);
        const double w = face * 0.5 * (kappa[a] + kappa[b]) * std::min(v[a], v[b]) / cell;
        centre += w;
        if (index[b] < 0) continue;  // a fixed neighbour: its value is data
        const std::size_t slot = static_cast<std::size_t>(3 + side * (k + 1));
        full.column[row + slot] = index[b];
        full.value[row + slot] = -w;
      }
    full.column[row + 3] = index[a];
    full.value[row + 3] = centre;
  });
  Csr out;  // the empty slots squeezed out
  out.begin.assign(rows + 1, 0);
  for (std::size_t i = 0; i < rows; ++i)
    for (std::size_t s = 0; s < kSlots; ++s)
      if (full.column[i * kSlots + s] >= 0) {
        out.column.push_back(full.column[i * kSlots + s]);
        out.value.push_back(full.value[i * kSlots + s]);
        ++out.begin[i + 1];
      }
  prefix_sum(out.begin);
  return out;
}

}  // namespace detail

namespace {

using detail::Csr;
using detail::for_each;
using Vector = std::vector<double>;

constexpr const char* kPrefix = "nlgeo_amg_";

void check(PetscErrorCode code, const char* what) { detail::check(code, "amg", what); }

}  // namespace

/// BoomerAMG set up on the full or the surrogate matrix; PCApply on the free points.
class PetscAmg final : public detail::AmgBackend {
 public:
  PetscAmg(const System& s, double sigma, double tau, const Vector& diag, bool surrogate) : sys_(s) {
    if (!(tau > 0.0) || !(sigma >= 0.0)) throw ParameterError("amg: needs tau > 0 and sigma >= 0");
    if (diag.size() != s.size()) throw ParameterError("amg: the diagonal has the wrong size");
    if (s.fixed_count == s.size()) throw ParameterError("amg: every point is fixed");
    detail::initialise_petsc();
    PetscInt m = 0;
    index_ = detail::free_index(s, m);
    csr_ = surrogate ? detail::surrogate_matrix(s, sigma, tau, diag, index_, 0, s.size()) : detail::full_matrix(s, sigma, tau, diag);
    shift_if_singular(sigma, diag);
    set_up();
  }
  PetscAmg(const PetscAmg&) = delete;
  PetscAmg& operator=(const PetscAmg&) = delete;
  ~PetscAmg() override {
    VecDestroy(&rv_);
    VecDestroy(&zv_);
    PCDestroy(&pc_);
    MatDestroy(&mat_);
  }

  void apply(const Vector& r, Vector& z) const override {
    const std::size_t n = sys_.size();
    PetscScalar* in = nullptr;
    check(VecGetArray(rv_, &in), "VecGetArray");
    for_each(n, [&](std::size_t a) {
      if (index_[a] >= 0) in[index_[a]] = r[a];
    });
    check(VecRestoreArray(rv_, &in), "VecRestoreArray");
    check(PCApply(pc_, rv_, zv_), "PCApply");
    const PetscScalar* out = nullptr;
    check(VecGetArrayRead(zv_, &out), "VecGetArrayRead");
    z.resize(n);
    for_each(n, [&](std::size_t a) { z[a] = index_[a] >= 0 ? out[index_[a]] : 0.0; });
    check(VecRestoreArrayRead(zv_, &out), "VecRestoreArrayRead");
  }
  std::int64_t nonzeros() const override { return static_cast<std::int64_t>(csr_.column.size()); }
  std::string type() const override {
    PCType name = nullptr;
    PCGetType(pc_, &name);
    return name != nullptr ? name : "";
  }

 private:
  /// A pure Neumann M (σ = 0, no Robin diagonal, no fixed values) is singular: a shift of 10⁻¹⁰
  /// of its largest diagonal keeps BoomerAMG's coarsest elimination regular.
  void shift_if_singular(double sigma, const Vector& diag) {
    if (sigma > 0.0 || sys_.fixed_count > 0 || std::any_of(diag.begin(), diag.end(), [](double d) { return d > 0.0; })) return;
    const std::size_t m = csr_.begin.size() - 1;
    auto diagonal = [&](std::size_t i, auto&& f) {
      for (auto k = csr_.begin[i]; k < csr_.begin[i + 1]; ++k)
        if (csr_.column[static_cast<std::size_t>(k)] == static_cast<PetscInt>(i)) f(csr_.value[static_cast<std::size_t>(k)]);
    };
    double top = 0.0;
    for (std::size_t i = 0; i < m; ++i) diagonal(i, [&](double& d) { top = std::max(top, d); });
    for (std::size_t i = 0; i < m; ++i) diagonal(i, [&](double& d) { d += 1e-10 * top; });
  }

  void set_up() {
    const auto m = static_cast<PetscInt>(csr_.begin.size() - 1);
    check(MatCreateSeqAIJWithArrays(PETSC_COMM_SELF, m, m, csr_.begin.data(), csr_.column.data(), csr_.value.data(), &mat_),
          "MatCreateSeqAIJWithArrays");
    check(MatSetOption(mat_, MAT_SYMMETRIC, PETSC_TRUE), "MatSetOption");
    check(MatSetOption(mat_, MAT_SPD, PETSC_TRUE), "MatSetOption");
    check(PCCreate(PETSC_COMM_SELF, &pc_), "PCCreate");
    check(PCSetOptionsPrefix(pc_, kPrefix), "PCSetOptionsPrefix");
    check(PCSetType(pc_, PCHYPRE), "PCSetType");
    check(PCHYPRESetType(pc_, "boomeramg"), "PCHYPRESetType");
    check(PCSetOperators(pc_, mat_, mat_), "PCSetOperators");
    check(PCSetFromOptions(pc_), "PCSetFromOptions");
    check(PCSetUp(pc_), "PCSetUp (BoomerAMG set-up)");
    check(VecCreateSeq(PETSC_COMM_SELF, m, &rv_), "VecCreateSeq");
    check(VecDuplicate(rv_, &zv_), "VecDuplicate");
  }

  const System& sys_;
  std::vector<PetscInt> index_;  // free index per point (−1: fixed)
  Csr csr_;                      // held while the Mat (which wraps it) lives
  Mat mat_ = nullptr;
  PC pc_ = nullptr;
  Vec rv_ = nullptr, zv_ = nullptr;  // the residual and the correction on the free points
};

}  // namespace nlgeo

nlgeo::detail::AmgBackend* nlgeo_amg_create(const nlgeo::System& system, double sigma, double tau, const std::vector<double>& diag,
                                            bool surrogate) {
  return new nlgeo::PetscAmg(system, sigma, tau, diag, surrogate);
}
