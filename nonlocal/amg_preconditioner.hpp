// Algebraic multigrid (hypre's BoomerAMG through PETSc) as the preconditioner of conjugate
// gradients on the solver's symmetric systems M = V (σ + τ (−L + D)) on the free points
// (nonlocal/detail/system_matrix.hpp), the alternative to the geometric cycle of nonlocal/multigrid
// (docs/design.md section 6, "Multigrid"). The outer CG stays the solver's own, on the
// matrix-free operator: BoomerAMG only applies one V-cycle to a residual.
//
// BoomerAMG is set up on an assembled matrix, either the nonlocal M itself (AmgMatrix::full: the
// operator's CSR, about δ³/h³ neighbours per row, 16 bytes per non-zero while it is assembled)
// or the 7-point surrogate that the geometric cycle aggregates (AmgMatrix::surrogate: face
// weights τ h^(d−2) ½(κ_a + κ_b) min(V_a, V_b)/h^d, the mass, Robin and fixed-neighbour parts on
// the diagonal). Built only with PETSc (CMake option NLGEO_WITH_PETSC, on when pkg-config finds
// PETSc); without it the constructor throws ParameterError naming the fix.
//
// With shared libraries PETSc lives in the module libnlgeo_petsc.so next to libnlgeo_nonlocal,
// loaded on the first construction (other programs never load PETSc and MPI); PETSc is
// initialised then, once per process, and never finalised. Its
// options carry the prefix "nlgeo_amg_": the defaults below are set only where the user has not
// set the option (PETSC_OPTIONS="-nlgeo_amg_pc_hypre_boomeramg_strong_threshold 0.25" overrides
// one; "-nlgeo_amg_pc_type gamg" swaps in PETSc's own smoothed-aggregation AMG).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlgeo/nonlocal/problem.hpp>

namespace nlgeo {

/// The matrix BoomerAMG is set up on.
enum class AmgMatrix {
  /// The assembled nonlocal M (every neighbour within δ).
  full,
  /// The 7-point surrogate of M (nearest neighbours only), as the geometric multigrid's first level.
  surrogate,
};

/// True when nlgeo was built with PETSc and its module loads (the AMG preconditioners exist).
bool amg_available();

/// One BoomerAMG V-cycle as the preconditioner B ≈ M⁻¹ of M = V (σ + τ (−L + D)) on the free
/// points of a System (see the file comment). Owns the PETSc objects; not copyable.
class AmgPreconditioner {
 public:
  /// Assembles the chosen matrix and sets BoomerAMG up on it.
  /// @param system the discrete problem (points, volumes, operator, fixed points); referenced by
  ///               apply(), so it must outlive the preconditioner.
  /// @param sigma  mass coefficient σ ≥ 0 (0 steady, 1/dt for a time step).
  /// @param tau    operator coefficient τ > 0.
  /// @param diag   D per point (the implicit Robin/Newton diagonal).
  /// @param which  the matrix BoomerAMG is set up on.
  /// @throw ParameterError without PETSc (the message names the fix) or for bad arguments;
  ///        ConvergenceError when PETSc fails to set BoomerAMG up.
  AmgPreconditioner(const System& system, double sigma, double tau, const std::vector<double>& diag, AmgMatrix which = AmgMatrix::full);
  ~AmgPreconditioner();
  AmgPreconditioner(const AmgPreconditioner&) = delete;
  AmgPreconditioner& operator=(const AmgPreconditioner&) = delete;

  /// z = B r, B ≈ M⁻¹ (one BoomerAMG V-cycle from z = 0); fixed points get 0. Not thread-safe.
  void apply(const std::vector<double>& r, std::vector<double>& z) const;

  /// Non-zeros of the matrix BoomerAMG was set up on (free rows only).
  std::int64_t matrix_nonzeros() const;
  /// The PETSc preconditioner type in use ("hypre" or what -nlgeo_amg_pc_type chose).
  std::string type() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace nlgeo
