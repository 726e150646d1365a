// A geometric multigrid V-cycle for the solver's symmetric systems M = V (σ + τ (−L + D)) on the
// free points (docs/design.md section 6, "Multigrid"), used as the preconditioner of conjugate
// gradients so that the iteration count no longer grows like 1/h.
//
// Level 0 is the matrix-free operator itself, smoothed by Jacobi-preconditioned Chebyshev
// polynomials of degree 2 on [λ/4, λ], λ ≥ λ_max(D⁻¹M) from a few Lanczos steps. Below it, the grid cells
// are aggregated 2 × 2 × 2 per level; each coarse level carries a 7-point (2D: 5, 1D: 3) operator
// whose face weights are half the sum of the finer level's crossing face weights — exactly the
// rediscretised Laplacian on full cells, and a Neumann one where the aggregates stop at Γ — with
// the mass, Robin and fixed-value parts summed over each aggregate. On level 0 that surrogate is
// built from the points' own κ and volumes with face weight κ̄ h^(d−2) (the local limit of the
// nonlocal operator with the second moment normalised, eq. 2). The coarsest level (a few
// thousand cells) is solved by a sparse Cholesky factorisation. Prolongation is piecewise
// constant, restriction its transpose, pre- and post-smoothing the same polynomial: the cycle is
// a symmetric positive definite preconditioner.
#pragma once

#include <memory>
#include <vector>

#include <nlgeo/nonlocal/problem.hpp>

namespace nlgeo {

namespace detail {
struct CoarseLevel;
}

/// The geometric multigrid V-cycle B ≈ M⁻¹ of M = V (σ + τ (−L + D)) on the free points of a
/// System (see the file comment). Owns its hierarchy; not copyable.
class MultigridPreconditioner {
 public:
  /// Builds the hierarchy: the Chebyshev bound on level 0, the aggregated coarse levels and the
  /// coarsest level's Cholesky factorisation.
  /// @param system the discrete problem; level 0 applies its operator, so it must outlive the
  ///               preconditioner.
  /// @param sigma  mass coefficient σ ≥ 0 (0 steady, 1/dt for a time step).
  /// @param tau    operator coefficient τ > 0.
  /// @param diag   D per point (the implicit Robin/Newton diagonal); copied.
  /// @throw ParameterError unless τ > 0 and σ ≥ 0, or when diag has the wrong size.
  MultigridPreconditioner(const System& system, double sigma, double tau, const std::vector<double>& diag);
  ~MultigridPreconditioner();
  MultigridPreconditioner(const MultigridPreconditioner&) = delete;
  MultigridPreconditioner& operator=(const MultigridPreconditioner&) = delete;

  /// z = B r, B ≈ M⁻¹ (one V-cycle from z = 0); fixed points get 0. Not thread-safe (work
  /// vectors are reused); the loops inside run in parallel and do not depend on the thread count.
  void apply(const std::vector<double>& r, std::vector<double>& z) const;

  /// Cells per level, level 0 first (the free points).
  std::vector<std::size_t> level_sizes() const;
  /// The Chebyshev bound λ on level 0 (≥ λ_max of D⁻¹M).
  double smoother_bound() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace nlgeo
