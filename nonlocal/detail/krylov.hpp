// Lanczos estimate of the largest eigenvalue of an operator self-adjoint in a weighted inner
// product (internal to nonlocal/): the explicit time-step limit and the multigrid smoother's
// Chebyshev interval both need it.
#pragma once

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdint>
#include <vector>

#include <nlgeo/nonlocal/detail/parallel.hpp>

namespace nlgeo::detail {

/// A deterministic start with every mode in it: values in [−½, ½) from a hash of the index,
/// 0 where `keep` is 0. `skip`: the stream's values before this process's first index (a
/// distributed system's global_first), so that every rank draws the whole system's start.
inline std::vector<double> lanczos_start(std::size_t n, const std::vector<double>& keep, std::int64_t skip = 0) {
  std::vector<double> q(n);
  std::uint64_t x = 0x9E3779B97F4A7C15ull;
  for (std::int64_t i = 0; i < skip; ++i) x ^= x << 13, x ^= x >> 7, x ^= x << 17;
  for (std::size_t i = 0; i < n; ++i) {
    x ^= x << 13, x ^= x >> 7, x ^= x << 17;
    q[i] = keep[i] != 0.0 ? static_cast<double>(x >> 11) / 9007199254740992.0 - 0.5 : 0.0;
  }
  return q;
}

/// The largest Ritz value θ and its residual bound |β_k s_k| (an eigenvalue lies within it of θ).
struct RitzValue {
  double theta = 0.0, residual = 0.0;
};

/// The largest Ritz value of `steps` Lanczos steps on A (apply(q, out): out = A q), A self-adjoint
/// in ⟨a, b⟩ = Σ weight_i a_i b_i, from lanczos_start(n, weight, skip). Ritz values approach
/// λ_max from below; callers add their own margin. Zero when the start vanishes (no weight
/// anywhere). A distributed system: weight 0 off this rank's rows, `total` the sum over the ranks
/// of each partial inner product, and apply exchanging q's halo itself.
template <class Apply, class Total = double (*)(double)>
RitzValue lanczos_largest(
    std::size_t n, Apply&& apply, const std::vector<double>& weight, int steps, std::int64_t skip = 0,
    Total&& total = [](double v) { return v; }) {
  auto dot_w = [&](const std::vector<double>& a, const std::vector<double>& b) {
    return total(sum(n, [&](std::size_t i) { return weight[i] * a[i] * b[i]; }));
  };
  std::vector<double> q = lanczos_start(n, weight, skip), previous(n, 0.0), w(n);
  const double q_norm = std::sqrt(dot_w(q, q));
  if (!(q_norm > 0.0)) return {};
  for (double& e : q) e /= q_norm;
  std::vector<double> alpha, beta;
  double b_prev = 0.0;
  for (int k = 0; k < steps; ++k) {
    apply(q, w);
    for_each(n, [&](std::size_t i) { w[i] -= b_prev * previous[i]; });
    const double a = dot_w(w, q);
    for_each(n, [&](std::size_t i) { w[i] -= a * q[i]; });
    const double b = std::sqrt(dot_w(w, w));
    alpha.push_back(a);
    beta.push_back(b);
    if (!(b > 1e-12 * std::abs(a))) break;  // an invariant subspace: T's spectrum is exact
    previous.swap(q);
    for_each(n, [&](std::size_t i) { q[i] = w[i] / b; });
    b_prev = b;
  }
  const auto m = static_cast<Eigen::Index>(alpha.size());
  Eigen::VectorXd diagonal = Eigen::Map<Eigen::VectorXd>(alpha.data(), m), off(std::max<Eigen::Index>(m - 1, 0));
  for (Eigen::Index k = 0; k + 1 < m; ++k) off[k] = beta[static_cast<std::size_t>(k)];
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> tri;
  tri.computeFromTridiagonal(diagonal, off, Eigen::ComputeEigenvectors);
  return {tri.eigenvalues()[m - 1], std::abs(beta.back() * tri.eigenvectors()(m - 1, m - 1))};
}

}  // namespace nlgeo::detail
