// Sums and maxima over a System's own rows, reduced over the ranks of a distributed build
// (internal to nonlocal/): on one process, the deterministic loops of nonlocal/detail/parallel.hpp over
// every point; on P ranks, each rank's owned rows, then the ranks' partial results in rank order.
#pragma once

#include <algorithm>
#include <span>
#include <vector>

#include <nlgeo/nonlocal/detail/parallel.hpp>
#include <nlgeo/nonlocal/problem.hpp>

namespace nlgeo::detail {

/// Σ f(a) over the owned points a, over all ranks.
template <class F>
double owned_sum(const System& sys, F&& f) {
  const auto [first, last] = sys.owned();
  double total = sum(last - first, [&](std::size_t k) { return f(first + k); });
  if (sys.part.distributed()) sys.part.ranks->sum(std::span<double>(&total, 1));
  return total;
}

/// max(0, f(a)) over the owned points a, over all ranks.
template <class F>
double owned_max(const System& sys, F&& f) {
  const auto [first, last] = sys.owned();
  double top = max_of(last - first, [&](std::size_t k) { return f(first + k); });
  if (sys.part.distributed()) sys.part.ranks->max(std::span<double>(&top, 1));
  return top;
}

/// Partial sums of this rank's rows, summed over the ranks in place.
inline void reduce_sums(const System& sys, std::span<double> values) {
  if (sys.part.distributed()) sys.part.ranks->sum(values);
}
inline void reduce_maxima(const System& sys, std::span<double> values) {
  if (sys.part.distributed()) sys.part.ranks->max(values);
}

/// Whether a is one of this process's rows.
inline bool owns(const System& sys, std::size_t a) {
  const auto [first, last] = sys.owned();
  return a >= first && a < last;
}

}  // namespace nlgeo::detail
