// The symmetric matrix every linear solve works with (internal to nonlocal/):
//   M = V (σ + τ (−L + D)) on the free points,
// V the point volumes, D ≥ 0 the implicit Robin/Newton diagonal; fixed points are left out
// (their rows and entries are 0). Conjugate gradients and the multigrid cycle both read it here.
#pragma once

#include <vector>

#include <nlgeo/nonlocal/detail/parallel.hpp>
#include <nlgeo/nonlocal/problem.hpp>

namespace nlgeo {
struct SolverOptions;
}

namespace nlgeo::detail {

/// One CG iteration reported to options.progress: the fraction is the share of the decades from
/// 1 to the tolerance that the relative residual has come down (the built-in CG and the KSP).
void report_iteration(const SolverOptions& options, int iteration, double residual);

/// 1 / M_ii on the free points, 0 on the fixed ones: the Jacobi preconditioner.
inline std::vector<double> system_inverse_diagonal(const System& sys, double sigma, double tau, const std::vector<double>& diag) {
  const auto& v = sys.points.volume;
  const std::vector<double>& ldiag = sys.op->diagonal();
  std::vector<double> inv(sys.size(), 0.0);
  for_each(sys.size(), [&](std::size_t a) {
    if (!sys.fixed[a]) inv[a] = 1.0 / (v[a] * (sigma + tau * (-ldiag[a] + diag[a])));
  });
  return inv;
}

/// out = M in (0 on the fixed points); `lx` is a work vector for L in.
inline void apply_system_matrix(const System& sys, double sigma, double tau, const std::vector<double>& diag, const std::vector<double>& in,
                                std::vector<double>& out, std::vector<double>& lx) {
  sys.op->apply(in, lx);
  const auto& v = sys.points.volume;
  out.resize(sys.size());
  for_each(sys.size(), [&](std::size_t a) { out[a] = sys.fixed[a] ? 0.0 : v[a] * (sigma * in[a] + tau * (-lx[a] + diag[a] * in[a])); });
}

}  // namespace nlgeo::detail
