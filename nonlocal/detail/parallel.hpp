// Deterministic parallel loops and reductions of the solvers (internal to nonlocal/): the split
// tree of every reduction depends on n and the grain only, never on the number of threads, so
// results are bitwise identical with 1 and 2 threads.
#pragma once

#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cstddef>

namespace nlgeo::detail {

constexpr std::size_t kGrain = 4096;

/// Σ f(i) over [0, n).
template <class F>
double sum(std::size_t n, F&& f) {
  return tbb::parallel_deterministic_reduce(
      tbb::blocked_range<std::size_t>(0, n, kGrain), 0.0,
      [&](const tbb::blocked_range<std::size_t>& r, double acc) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) acc += f(i);
        return acc;
      },
      [](double a, double b) { return a + b; });
}

/// max(0, f(i)) over [0, n).
template <class F>
double max_of(std::size_t n, F&& f) {
  return tbb::parallel_deterministic_reduce(
      tbb::blocked_range<std::size_t>(0, n, kGrain), 0.0,
      [&](const tbb::blocked_range<std::size_t>& r, double acc) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) acc = std::max(acc, f(i));
        return acc;
      },
      [](double a, double b) { return std::max(a, b); });
}

/// f(i) for every i in [0, n), in parallel.
template <class F>
void for_each(std::size_t n, F&& f) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) f(i);
  });
}

}  // namespace nlgeo::detail
