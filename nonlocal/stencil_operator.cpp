#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <sstream>
#include <tuple>
#include <type_traits>
#include <utility>

#include <nlgeo/nonlocal/stencil_operator.hpp>

#ifdef __linux__
#include <sys/mman.h>
#endif

#include <nlgeo/geometry/errors.hpp>

namespace nlgeo {
namespace {

/// What a run's rows read and write: row i0 + r reads its t-th neighbour (column order) at
/// value[offset[t] + r] (f_j u_j with f_j = V_j/h^d, or 0 where the node is not a point) and, for
/// variable κ, κ_j at kappa_of[offset[t] + r].
struct RunRows {
  const double* value;
  const double* kappa_of;
  const std::int32_t* offset;
  const double* weight;
  std::size_t count;
  const double* u;
  const double* kappa;
  const double* diagonal;
  double* out;
};

// Four doubles (GCC/Clang vector extension): two SSE2 registers on baseline x86-64, one AVX2
// register in the AVX2 build of the kernel. Plain IEEE adds and multiplies lane by lane (AVX2
// without FMA: no multiply-add is fused), so both builds give the same bits. Loaded and stored
// with memcpy, never passed by value (its ABI differs between the builds).
using Vec4 = double __attribute__((vector_size(32)));

// Every row sums its neighbours in the same order, whichever code path or instruction set takes
// it: four partial sums over t mod 4 (t in column order; they break the chain of dependent
// additions), combined as (a0 + a1) + (a2 + a3):
//   unit (κ ≡ 1):               (L u)_i = Σ_t (2 w_t) f_j u_j + d_i u_i
//   uniform (κ_j = κ_i on the   (L u)_i = κ_i Σ_t (2 w_t) u_j + d_i u_i
//     whole window, interior)
//   variable:                   (L u)_i = κ_i Σ_t w_t f_j u_j + Σ_t w_t κ_j f_j u_j + d_i u_i
// Which form a row takes is fixed at construction, so results depend neither on the thread count
// nor on how rows are grouped into blocks. With κ = 1 the three give the same bits (doubling is
// exact), so an operator whose κ is 1 away from Γ reads κ only near Γ.
enum class Coefficient { unit, uniform, variable };

/// Calls term(t, t mod 4) for t = 0 .. count − 1 in column order: the one summation order every
/// code path shares (the vector blocks and the single rows).
template <typename Term>
[[gnu::always_inline]] inline void in_summation_order(std::size_t count, Term&& term) {
  std::size_t t = 0;
  for (; t + 4 <= count; t += 4) {
    term(t, 0);
    term(t + 1, 1);
    term(t + 2, 2);
    term(t + 3, 3);
  }
  if (t < count) term(t++, 0);
  if (t < count) term(t++, 1);
  if (t < count) term(t++, 2);
}

/// Rows i0 + r .. i0 + r + Vectors × lanes(V) − 1, side by side in registers.
template <typename V, int Vectors, Coefficient C>
[[gnu::always_inline]] inline void block_rows(const RunRows& x, std::size_t i0, std::size_t r) {
  constexpr int kLanes = static_cast<int>(sizeof(V) / sizeof(double));
  V a[4][Vectors], b[4][Vectors];
  for (int lane = 0; lane < 4; ++lane)
    for (int v = 0; v < Vectors; ++v) a[lane][v] = b[lane][v] = V{};
  auto term = [&](std::size_t t, int lane) {
    V w;
    for (int k = 0; k < kLanes; ++k) w[k] = x.weight[t];
    const std::size_t e = static_cast<std::size_t>(x.offset[t]) + r;
    for (int v = 0; v < Vectors; ++v) {
      V value;
      std::memcpy(&value, x.value + e + kLanes * v, sizeof value);
      a[lane][v] += w * value;
      if constexpr (C == Coefficient::variable) {
        V k;
        std::memcpy(&k, x.kappa_of + e + kLanes * v, sizeof k);
        b[lane][v] += w * (k * value);
      }
    }
  };
  in_summation_order(x.count, term);
  for (int v = 0; v < Vectors; ++v) {
    const std::size_t i = i0 + r + static_cast<std::size_t>(kLanes * v);
    V sum = (a[0][v] + a[1][v]) + (a[2][v] + a[3][v]), d, ui;
    if constexpr (C != Coefficient::unit) {
      V k;
      std::memcpy(&k, x.kappa + i, sizeof k);
      sum = k * sum;
      if constexpr (C == Coefficient::variable) sum += (b[0][v] + b[1][v]) + (b[2][v] + b[3][v]);
    }
    std::memcpy(&d, x.diagonal + i, sizeof d);
    std::memcpy(&ui, x.u + i, sizeof ui);
    sum += d * ui;
    std::memcpy(x.out + i, &sum, sizeof sum);
  }
}

/// Row i0 + r alone, in the same order.
template <Coefficient C>
[[gnu::always_inline]] inline void single_row(const RunRows& x, std::size_t i0, std::size_t r) {
  double a[4] = {}, b[4] = {};
  auto term = [&](std::size_t t, int lane) {
    const std::size_t e = static_cast<std::size_t>(x.offset[t]) + r;
    const double value = x.value[e];
    a[lane] += x.weight[t] * value;
    if constexpr (C == Coefficient::variable) b[lane] += x.weight[t] * (x.kappa_of[e] * value);
  };
  in_summation_order(x.count, term);
  const std::size_t i = i0 + r;
  double sum = (a[0] + a[1]) + (a[2] + a[3]);
  if constexpr (C != Coefficient::unit) sum = x.kappa[i] * sum;
  if constexpr (C == Coefficient::variable) sum += (b[0] + b[1]) + (b[2] + b[3]);
  x.out[i] = sum + x.diagonal[i] * x.u[i];
}

/// All rows of a run: register blocks of Big × lanes(V) rows, then of 4 rows, then single rows.
template <typename V, int Big, Coefficient C>
[[gnu::always_inline]] inline void run_rows_in_blocks(const RunRows& x, std::size_t first, std::size_t length) {
  constexpr std::size_t kRows = Big * sizeof(V) / sizeof(double);
  std::size_t r = 0;
  for (; r + kRows <= length; r += kRows) block_rows<V, Big, C>(x, first, r);
  for (; r + 4 <= length; r += 4) block_rows<Vec4, 1, C>(x, first, r);
  for (; r < length; ++r) single_row<C>(x, first, r);
}

// Accumulators (4 partial sums × vectors, twice with variable κ): 8 SSE2 registers for 4 rows
// (16 with variable κ), 8 AVX2 registers for 8 rows (4 with variable κ).
template <Coefficient C>
void run_rows_baseline(const RunRows& x, std::size_t first, std::size_t length) {
  run_rows_in_blocks<Vec4, 1, C>(x, first, length);
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define NLGEO_HAVE_AVX2_KERNEL 1
template <Coefficient C>
[[gnu::target("avx2")]] void run_rows_avx2(const RunRows& x, std::size_t first, std::size_t length) {
  run_rows_in_blocks<Vec4, C == Coefficient::variable ? 1 : 2, C>(x, first, length);
}
#endif

/// The rows of one run, with the widest vectors the processor has (the same bits either way).
template <Coefficient C>
void run_rows(const RunRows& x, std::size_t first, std::size_t length) {
#ifdef NLGEO_HAVE_AVX2_KERNEL
  static const bool avx2 = __builtin_cpu_supports("avx2");
  if (avx2) return run_rows_avx2<C>(x, first, length);
#endif
  run_rows_baseline<C>(x, first, length);
}

/// Second moments of a block of four rows: sum[c] = Σ_t factor[6t + c] values[base[t] + lane],
/// t in column order (one order for every build, as in the apply kernel).
[[gnu::always_inline]] inline void moment_block(const double* values, const std::size_t* base, const double* factor, std::size_t columns,
                                                double* out) {
  Vec4 sum[6] = {};
  for (std::size_t t = 0; t < columns; ++t) {
    Vec4 v;
    std::memcpy(&v, values + base[t], sizeof v);
    for (std::size_t c = 0; c < 6; ++c) sum[c] += factor[t * 6 + c] * v;
  }
  std::memcpy(out, sum, sizeof sum);
}

void moment_block_baseline(const double* values, const std::size_t* base, const double* factor, std::size_t columns, double* out) {
  moment_block(values, base, factor, columns, out);
}

#ifdef NLGEO_HAVE_AVX2_KERNEL
[[gnu::target("avx2")]] void moment_block_avx2(const double* values, const std::size_t* base, const double* factor, std::size_t columns,
                                               double* out) {
  moment_block(values, base, factor, columns, out);
}
#endif

/// moment_block with the widest vectors the processor has (the same bits either way).
void moment_block_best(const double* values, const std::size_t* base, const double* factor, std::size_t columns, double* out) {
#ifdef NLGEO_HAVE_AVX2_KERNEL
  static const bool avx2 = __builtin_cpu_supports("avx2");
  if (avx2) return moment_block_avx2(values, base, factor, columns, out);
#endif
  moment_block_baseline(values, base, factor, columns, out);
}

/// Asks the kernel for transparent huge pages on a large fresh array (fewer page faults when it is
/// first written, fewer TLB misses when it is read); a hint, without effect elsewhere.
void advise_huge_pages([[maybe_unused]] void* data, [[maybe_unused]] std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  const auto begin = (reinterpret_cast<std::uintptr_t>(data) + kHuge - 1) & ~(kHuge - 1);
  const auto end = (reinterpret_cast<std::uintptr_t>(data) + bytes) & ~(kHuge - 1);
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#endif
}

}  // namespace

PointSet points_inside(const UniformGrid& grid, const std::function<double(const Vec3&)>& signed_distance) {
  PointSet points;
  points.nodes.grid = grid;
  for (std::int64_t i = 0; i < grid.node_count(); ++i)
    if (signed_distance(grid.position(grid.coord(i))) < 0.0) points.nodes.nodes.push_back(i);
  if (points.nodes.nodes.empty()) {
    std::ostringstream msg;
    msg << "no grid node (spacing " << grid.spacing << ") lies inside the domain: the spacing is larger than the part; "
        << "use a smaller h";
    throw ParameterError(msg.str());
  }
  points.volume.assign(points.nodes.size(), grid.cell_volume());
  return points;
}

void multiply(const SparseRowMatrix& a, const std::vector<double>& x, std::vector<double>& y) {
  if (x.size() != static_cast<std::size_t>(a.cols()))
    throw ParameterError("sparse product with a vector of " + std::to_string(x.size()) + " values for " + std::to_string(a.cols()) +
                         " columns");
  if (!a.isCompressed()) throw ParameterError("sparse product needs a compressed matrix; call makeCompressed() first");
  y.resize(static_cast<std::size_t>(a.rows()));
  const std::int64_t* outer = a.outerIndexPtr();
  const std::int64_t* inner = a.innerIndexPtr();
  const double* value = a.valuePtr();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, y.size(), 1024), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      double sum = 0.0;
      for (std::int64_t k = outer[i]; k < outer[i + 1]; ++k) sum += value[k] * x[static_cast<std::size_t>(inner[k])];
      y[i] = sum;
    }
  });
}

StencilOperator::StencilOperator(const PointSet& points, const Stencil& stencil, std::vector<double> kappa)
    : StencilOperator(points, stencil, StencilOperatorOptions{.kappa = std::move(kappa), .allow_zero_kappa = false, .cut = {}}) {}

StencilOperator::StencilOperator(const PointSet& points, const Stencil& stencil, StencilOperatorOptions options)
    : points_(points), stencil_(stencil), kappa_(std::move(options.kappa)) {
  const UniformGrid& g = points_.nodes.grid;
  if (g.dimension != stencil_.dimension || std::abs(g.spacing - stencil_.spacing) > 1e-12 * g.spacing) {
    std::ostringstream msg;
    msg << "the stencil (dimension " << stencil_.dimension << ", h = " << stencil_.spacing << ") does not match the points (dimension "
        << g.dimension << ", h = " << g.spacing << ")";
    throw ParameterError(msg.str());
  }
  const std::size_t n = points_.size();
  if (points_.volume.size() != n)
    throw ParameterError("the point set has " + std::to_string(points_.volume.size()) + " volumes for " + std::to_string(n) +
                         " points; give every point its volume V_i (h^d for a full cell)");
  for (double v : points_.volume)
    if (!(v > 0.0) || !std::isfinite(v))
      throw ParameterError("point volumes must be positive and finite, got " + std::to_string(v) + "; drop points with no volume");
  if (!kappa_.empty() && kappa_.size() != n)
    throw ParameterError("kappa has " + std::to_string(kappa_.size()) + " values for " + std::to_string(n) + " points");
  if (options.allow_zero_kappa) {
    bool positive = false;
    for (double k : kappa_) {
      if (!(k >= 0.0) || !std::isfinite(k))
        throw ParameterError("the coefficient kappa must be non-negative and finite everywhere, got " + std::to_string(k));
      positive = positive || k > 0.0;
    }
    if (!kappa_.empty() && !positive)
      throw ParameterError("the coefficient kappa is zero everywhere: the operator would vanish; give it a positive value somewhere");
  } else {
    for (double k : kappa_)
      if (!(k > 0.0) || !std::isfinite(k))
        throw ParameterError("the diffusion coefficient kappa must be positive everywhere, got " + std::to_string(k) +
                             " (zeros are allowed only with allow_zero_kappa, for the diffuse-domain coefficient)");
  }
  if (n > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw ParameterError("too many points (" + std::to_string(n) + ") for 32-bit neighbour indices; use a coarser grid");
  const double cell = g.cell_volume();
  bool reduced = false;
  for (double v : points_.volume) reduced = reduced || v / cell != 1.0;
  if (reduced) {
    volume_factor_.resize(n);
    for (std::size_t i = 0; i < n; ++i) volume_factor_[i] = points_.volume[i] / cell;
  }
  build();
  cut_pairs(std::move(options.cut));
}

void StencilOperator::cut_pairs(std::vector<CutPair> cut) {
  const std::size_t n = points_.size();
  const UniformGrid& g = points_.nodes.grid;
  for (std::size_t k = 0; k < cut.size(); ++k) {
    const CutPair& c = cut[k];
    if (c.row < 0 || c.column < 0 || static_cast<std::size_t>(c.row) >= n || static_cast<std::size_t>(c.column) >= n || c.offset < 0 ||
        static_cast<std::size_t>(c.offset) >= stencil_.offsets.size())
      throw ParameterError("cut pair " + std::to_string(k) + " names a point or stencil offset that does not exist");
    if (k > 0 && !(cut[k - 1] < c)) throw ParameterError("cut pairs must be sorted by row, then column, without repeats");
    const Coord a = g.coord(points_.nodes.nodes[static_cast<std::size_t>(c.row)]);
    const Coord b = g.coord(points_.nodes.nodes[static_cast<std::size_t>(c.column)]);
    const auto& o = stencil_.offsets[static_cast<std::size_t>(c.offset)].offset;
    if (b[0] - a[0] != o[0] || b[1] - a[1] != o[1] || b[2] - a[2] != o[2])
      throw ParameterError("cut pair " + std::to_string(k) + ": its stencil offset is not the step from its row to its column");
  }
  cut_ = std::move(cut);
  cut_value_.resize(cut_.size());
  for (std::size_t k = 0; k < cut_.size(); ++k) {
    const CutPair& c = cut_[k];
    cut_value_[k] = coefficient(static_cast<std::size_t>(c.row), static_cast<std::size_t>(c.column), static_cast<std::size_t>(c.offset));
    diagonal_[static_cast<std::size_t>(c.row)] += cut_value_[k];  // the diagonal holds −Σ a_ij over the kept neighbours
  }
  neighbour_count_ -= static_cast<std::int64_t>(cut_.size());
}

std::pair<std::size_t, std::size_t> StencilOperator::cuts_of(std::size_t first, std::size_t last) const {
  const auto below = [](const CutPair& c, std::size_t row) { return static_cast<std::size_t>(c.row) < row; };
  return {static_cast<std::size_t>(std::lower_bound(cut_.begin(), cut_.end(), first, below) - cut_.begin()),
          static_cast<std::size_t>(std::lower_bound(cut_.begin(), cut_.end(), last, below) - cut_.begin())};
}

double StencilOperator::coefficient(std::size_t i, std::size_t j, std::size_t o) const {
  double c = (kappa_.empty() ? 2.0 : kappa_[i] + kappa_[j]) * stencil_.offsets[o].weight;
  if (!volume_factor_.empty()) c *= volume_factor_[j];
  return c;
}

std::size_t StencilOperator::window_starts(std::int32_t length, std::size_t* start) const {
  std::size_t size = 0;
  for (std::size_t l = 0; l < lines_.size(); ++l) {
    start[l] = size;
    size += static_cast<std::size_t>(length + lines_[l].hi - lines_[l].lo);
  }
  return size;
}

void StencilOperator::window_indices(std::size_t r, const std::size_t* start, std::size_t size, std::int32_t* index) const {
  std::fill(index, index + size, -1);
  const std::size_t lines = lines_.size();
  for (std::size_t l = 0; l < lines; ++l)
    for (auto s = static_cast<std::size_t>(segment_begin_[r * lines + l]); s < static_cast<std::size_t>(segment_begin_[r * lines + l + 1]);
         ++s) {
      const Segment& seg = segments_[s];
      for (std::int32_t k = 0; k < seg.length; ++k) index[start[l] + static_cast<std::size_t>(seg.offset + k)] = seg.first + k;
    }
}

// Per block of stretches: the runs, their segments per line, and the counts.
struct StencilOperator::BlockResult {
  std::vector<Run> runs;
  std::vector<std::int32_t> count;  // segments per (run, line)
  std::vector<Segment> segments;
  std::int64_t neighbours = 0, interior = 0;
  double bound = 0.0;
};

// Scratch of one stretch: its window (the array index of every node its rows can reach, per
// stencil line, −1 where the node is not a point) and, per row, whether it is interior.
struct StencilOperator::StretchWindow {
  std::int32_t first = 0, length = 0;
  std::vector<std::size_t> start;  // start of each stencil line's window
  std::vector<std::int32_t> index, reach;
  std::vector<std::uint8_t> interior;
};

void StencilOperator::build() {
  const std::vector<std::int64_t>& nodes = points_.nodes.nodes;
  const std::size_t n = nodes.size();
  const InteriorRow full = build_columns();
  diagonal_.resize(n);

  // Stretches: maximal sets of consecutive points of one grid line.
  std::vector<std::int32_t> stretch_begin;
  for (std::size_t i = 0; i < n; ++i)
    if (i == 0 || nodes[i] != nodes[i - 1] + 1 || nodes[i] % points_.nodes.grid.dims[0] == 0)
      stretch_begin.push_back(static_cast<std::int32_t>(i));
  stretch_begin.push_back(static_cast<std::int32_t>(n));
  const std::size_t stretches = stretch_begin.size() - 1;

  // Blocks of stretches in parallel, joined in block order: the runs do not depend on the thread
  // count.
  constexpr std::size_t kBlock = 64;
  const std::size_t blocks = (stretches + kBlock - 1) / kBlock;
  std::vector<BlockResult> results(blocks);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks), [&](const auto& range) {
    StretchWindow w;
    w.start.resize(lines_.size());
    for (std::size_t block = range.begin(); block != range.end(); ++block)
      for (std::size_t st = block * kBlock; st < std::min(stretches, (block + 1) * kBlock); ++st) {
        w.first = stretch_begin[st];
        w.length = stretch_begin[st + 1] - w.first;
        fill_window(w);
        row_sums(w, full, results[block]);
        cut_runs(w, results[block]);
      }
  });
  join_blocks(results);
}

StencilOperator::InteriorRow StencilOperator::build_columns() {
  // The stencil in column order: lines in (oz, oy) order, o_x ascending within a line.
  std::map<std::tuple<int, int, int>, std::size_t> by_offset;  // (oz, oy, ox) → stencil offset
  std::map<std::pair<int, int>, std::pair<int, int>> extent;   // (oz, oy) → (lo, hi)
  for (std::size_t o = 0; o < stencil_.offsets.size(); ++o) {
    const auto& off = stencil_.offsets[o].offset;
    if (!by_offset.emplace(std::make_tuple(off[2], off[1], off[0]), o).second)
      throw ParameterError("the stencil lists the offset (" + std::to_string(off[0]) + ", " + std::to_string(off[1]) + ", " +
                           std::to_string(off[2]) + ") twice");
    auto [it, inserted] = extent.try_emplace(std::make_pair(off[2], off[1]), off[0], off[0]);
    if (!inserted) it->second = {std::min(it->second.first, off[0]), std::max(it->second.second, off[0])};
  }
  for (const auto& [key, range] : extent) lines_.push_back({.oy = key.second, .oz = key.first, .lo = range.first, .hi = range.second});
  const double kernel_factor = kappa_.empty() ? 2.0 : 1.0;
  for (const auto& [key, o] : by_offset) {  // (oz, oy, ox) order is column order
    const auto line = static_cast<std::size_t>(
        std::find_if(lines_.begin(), lines_.end(), [&](const Line& l) { return l.oz == std::get<0>(key) && l.oy == std::get<1>(key); }) -
        lines_.begin());
    column_offset_.push_back(static_cast<std::int32_t>(o));
    column_line_.push_back(static_cast<std::int32_t>(line));
    column_shift_.push_back(std::get<2>(key) - lines_[line].lo);
    column_weight_.push_back(kernel_factor * stencil_.offsets[o].weight);
    if (!kappa_.empty()) unit_weight_.push_back(2.0 * stencil_.offsets[o].weight);
  }
  int widest = 0;
  for (const Line& l : lines_) widest = std::max(widest, l.hi - l.lo);
  stride_ = static_cast<std::size_t>(kMaxRun + widest);
  for (std::size_t t = 0; t < column_offset_.size(); ++t)
    gather_offset_.push_back(static_cast<std::int32_t>(static_cast<std::size_t>(column_line_[t]) * stride_) + column_shift_[t]);

  // Diagonal and absolute row sum of an interior row with κ ≡ 1 (all alike), summed in column
  // order like every other row.
  InteriorRow full;
  for (std::size_t t = 0; t < column_offset_.size(); ++t) {
    const double c = 2.0 * stencil_.offsets[static_cast<std::size_t>(column_offset_[t])].weight;
    full.diagonal -= c;
    full.abs_sum += std::abs(c);
  }
  return full;
}

void StencilOperator::fill_window(StretchWindow& w) const {
  // Per stencil line, the points on the neighbouring grid line within the stretch's window (one
  // binary search, then a walk).
  const UniformGrid& g = points_.nodes.grid;
  const std::vector<std::int64_t>& nodes = points_.nodes.nodes;
  const std::size_t lines = lines_.size(), size = window_starts(w.length, w.start.data());
  const Coord c = g.coord(nodes[static_cast<std::size_t>(w.first)]);
  w.index.assign(size, -1);
  for (std::size_t l = 0; l < lines; ++l) {
    const Line& line = lines_[l];
    const int y = c[1] + line.oy, z = c[2] + line.oz;
    const int wx0 = c[0] + line.lo, wx1 = c[0] + w.length - 1 + line.hi;
    const int cx0 = std::max(wx0, 0), cx1 = std::min(wx1, g.dims[0] - 1);  // never wrap around an x edge
    if (y < 0 || y >= g.dims[1] || z < 0 || z >= g.dims[2] || cx0 > cx1) continue;
    const std::int64_t lin0 = g.linear_index({cx0, y, z}), lin1 = g.linear_index({cx1, y, z});
    const std::size_t e0 = w.start[l] + static_cast<std::size_t>(cx0 - wx0);
    for (auto q = static_cast<std::size_t>(std::lower_bound(nodes.begin(), nodes.end(), lin0) - nodes.begin());
         q < nodes.size() && nodes[q] <= lin1; ++q)
      w.index[e0 + static_cast<std::size_t>(nodes[q] - lin0)] = static_cast<std::int32_t>(q);
  }
  // reach[e]: how many window entries from e on are points of full volume; a row is interior
  // when every line's whole range is.
  w.reach.assign(size, 0);
  for (std::size_t l = 0; l < lines; ++l) {
    const std::size_t end = l + 1 < lines ? w.start[l + 1] : size;
    for (std::size_t e = end; e-- > w.start[l];) {
      const bool full = w.index[e] >= 0 && (volume_factor_.empty() || volume_factor_[static_cast<std::size_t>(w.index[e])] == 1.0);
      w.reach[e] = full ? 1 + (e + 1 < end ? w.reach[e + 1] : 0) : 0;
    }
  }
  w.interior.assign(static_cast<std::size_t>(w.length), kGathered);
  for (std::int32_t k = 0; k < w.length; ++k) {
    bool full = true;
    for (std::size_t l = 0; l < lines && full; ++l) full = w.reach[w.start[l] + static_cast<std::size_t>(k)] > lines_[l].hi - lines_[l].lo;
    if (full) w.interior[static_cast<std::size_t>(k)] = uniform_window(w, k) ? kInPlaceUniform : kInPlace;
  }
}

bool StencilOperator::uniform_window(const StretchWindow& w, std::int32_t k) const {
  // Every node of row k's window (all points: the row is interior) has the row's own κ.
  if (kappa_.empty()) return false;
  const double own = kappa_[static_cast<std::size_t>(w.first + k)];
  for (std::size_t l = 0; l < lines_.size(); ++l) {
    const std::size_t e0 = w.start[l] + static_cast<std::size_t>(k), e1 = e0 + static_cast<std::size_t>(lines_[l].hi - lines_[l].lo);
    for (std::size_t e = e0; e <= e1; ++e)
      if (kappa_[static_cast<std::size_t>(w.index[e])] != own) return false;
  }
  return true;
}

void StencilOperator::row_sums(const StretchWindow& w, InteriorRow full, BlockResult& out) {
  // Each row's diagonal, absolute row sum and neighbour count, in column order.
  const std::size_t columns = column_offset_.size();
  for (std::int32_t k = 0; k < w.length; ++k) {
    const auto i = static_cast<std::size_t>(w.first + k);
    const std::uint8_t kind = w.interior[static_cast<std::size_t>(k)];
    const bool interior = kind != kGathered;
    if ((interior && kappa_.empty()) || (kind == kInPlaceUniform && kappa_[i] == 1.0)) {
      diagonal_[i] = full.diagonal;
      out.bound = std::max(out.bound, std::abs(full.diagonal) + full.abs_sum);
      out.neighbours += static_cast<std::int64_t>(columns);
      ++out.interior;
      continue;
    }
    double d = 0.0, abs_sum = 0.0;
    for (std::size_t t = 0; t < columns; ++t) {
      const std::int32_t j = w.index[w.start[static_cast<std::size_t>(column_line_[t])] + static_cast<std::size_t>(k + column_shift_[t])];
      if (j < 0) continue;
      const double a = coefficient(i, static_cast<std::size_t>(j), static_cast<std::size_t>(column_offset_[t]));
      d -= a;
      abs_sum += std::abs(a);
      ++out.neighbours;
    }
    diagonal_[i] = d;
    out.bound = std::max(out.bound, std::abs(d) + abs_sum);
    out.interior += interior ? 1 : 0;
  }
}

void StencilOperator::cut_runs(const StretchWindow& w, BlockResult& out) const {
  // The stretch cut into runs of rows alike (interior or not, at most kMaxRun), each with the
  // segments of its window (rows k0 .. k1 − 1 see window entries k0 .. k1 − 1 + hi − lo of every
  // line).
  const std::size_t lines = lines_.size();
  auto kind = [&](std::int32_t k) { return w.interior[static_cast<std::size_t>(k)]; };
  for (std::int32_t k0 = 0; k0 < w.length;) {
    const bool interior = kind(k0) != kGathered;
    std::int32_t k1 = k0 + 1;
    while (k1 < w.length && k1 - k0 < kMaxRun && (kind(k1) != kGathered) == interior) ++k1;
    Run run{w.first + k0, k1 - k0, interior ? 1 : 0};
    if (interior) {  // its uniform rows: one range per run (a second one starts the next run)
      std::int32_t u0 = k0, u1, next;
      while (u0 < k1 && kind(u0) != kInPlaceUniform) ++u0;
      for (u1 = u0; u1 < k1 && kind(u1) == kInPlaceUniform;) ++u1;
      for (next = u1; next < k1 && kind(next) != kInPlaceUniform;) ++next;
      k1 = next;
      run = {w.first + k0, k1 - k0, 1, u0 - k0, u1 - k0};
    }
    out.runs.push_back(run);
    for (std::size_t l = 0; l < lines; ++l) {
      std::int32_t segments = 0;
      const std::size_t e0 = w.start[l] + static_cast<std::size_t>(k0),
                        e1 = w.start[l] + static_cast<std::size_t>(k1 + lines_[l].hi - lines_[l].lo);
      for (std::size_t e = e0; e < e1;) {
        if (w.index[e] < 0) {
          ++e;
          continue;
        }
        Segment seg{static_cast<std::int32_t>(e - e0), 1, w.index[e]};
        for (++e; e < e1 && w.index[e] == w.index[e - 1] + 1; ++e) ++seg.length;
        out.segments.push_back(seg);
        ++segments;
      }
      out.count.push_back(segments);
    }
    k0 = k1;
  }
}

void StencilOperator::join_blocks(std::vector<BlockResult>& results) {
  const std::size_t lines = lines_.size();
  std::size_t run_total = 0, segment_total = 0;
  for (const BlockResult& b : results) {
    run_total += b.runs.size();
    segment_total += b.segments.size();
  }
  runs_.reserve(run_total);
  segments_.reserve(segment_total);
  segment_begin_.assign(run_total * lines + 1, 0);
  std::size_t at = 0;
  for (BlockResult& b : results) {
    runs_.insert(runs_.end(), b.runs.begin(), b.runs.end());
    for (std::int32_t count : b.count) {
      segment_begin_[at + 1] = segment_begin_[at] + count;
      ++at;
    }
    segments_.insert(segments_.end(), b.segments.begin(), b.segments.end());
    neighbour_count_ += b.neighbours;
    interior_rows_ += b.interior;
    row_sum_bound_ = std::max(row_sum_bound_, b.bound);
    b = BlockResult{};
  }
}

template <bool Variable, bool Volumes>
void StencilOperator::apply_runs(const std::vector<double>& u, std::vector<double>& out, std::size_t run_begin, std::size_t run_end) const {
  const std::size_t lines = lines_.size(), columns = column_offset_.size();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(run_begin, run_end, 8), [&](const auto& range) {
    // Other runs work in local buffers: the gathered neighbour lines (stencil line l's window at
    // l × stride_), and the rows' own u, d, κ and results, padded to whole blocks of 4 rows.
    std::vector<double> g1(lines * stride_), g2(Variable ? lines * stride_ : 0);
    std::vector<double> own_u(kMaxRun), own_diagonal(kMaxRun), own_kappa(Variable ? kMaxRun : 0), own_out(kMaxRun);
    std::vector<std::int32_t> offset(columns), line_first(lines);
    for (std::size_t r = range.begin(); r != range.end(); ++r) {
      const Run& run = runs_[r];
      const auto first = static_cast<std::size_t>(run.first), length = static_cast<std::size_t>(run.length);
      const std::int32_t* begin = &segment_begin_[r * lines];
      if (run.interior) {
        // One segment per line covers its window: read u (and κ) in place, rows a .. b − 1 of
        // the run at a time (the uniform range, and the variable rows on either side).
        for (std::size_t l = 0; l < lines; ++l) line_first[l] = segments_[static_cast<std::size_t>(begin[l])].first;
        auto rows = [&](std::int32_t a, std::int32_t b, auto form) {
          if (a >= b) return;
          for (std::size_t t = 0; t < columns; ++t)
            offset[t] = line_first[static_cast<std::size_t>(column_line_[t])] + column_shift_[t] + a;
          constexpr Coefficient C = decltype(form)::value;
          const RunRows x{u.data(),  kappa_.data(), offset.data(), C == Coefficient::uniform ? unit_weight_.data() : column_weight_.data(),
                          columns,   u.data(),      kappa_.data(), diagonal_.data(),
                          out.data()};
          run_rows<C>(x, first + static_cast<std::size_t>(a), static_cast<std::size_t>(b - a));
        };
        using Own = std::integral_constant<Coefficient, Variable ? Coefficient::variable : Coefficient::unit>;
        if constexpr (Variable) {
          rows(0, run.uniform_begin, Own{});
          rows(run.uniform_begin, run.uniform_end, std::integral_constant<Coefficient, Coefficient::uniform>{});
          rows(run.uniform_end, run.length, Own{});
        } else {
          rows(0, run.length, Own{});
        }
        continue;
      }
      // Gather the neighbour lines, 0 where the node is not a point (runs here are short: a few
      // rows near Γ). The padding rows read zeros and their results are dropped.
      const std::size_t padded = (length + 3) / 4 * 4;
      for (std::size_t l = 0; l < lines; ++l) {
        double* line = g1.data() + l * stride_;
        double* line_kappa = Variable ? g2.data() + l * stride_ : nullptr;
        const auto used = static_cast<std::int32_t>(padded) + lines_[l].hi - lines_[l].lo;
        std::int32_t e = 0;
        for (auto s = static_cast<std::size_t>(begin[l]); s < static_cast<std::size_t>(begin[l + 1]); ++s) {
          const Segment& seg = segments_[s];
          for (; e < seg.offset; ++e) {
            line[e] = 0.0;
            if constexpr (Variable) line_kappa[e] = 0.0;
          }
          for (std::int32_t k = 0; k < seg.length; ++k, ++e) {
            const auto j = static_cast<std::size_t>(seg.first + k);
            line[e] = Volumes ? u[j] * volume_factor_[j] : u[j];
            if constexpr (Variable) line_kappa[e] = kappa_[j];
          }
        }
        for (; e < used; ++e) {
          line[e] = 0.0;
          if constexpr (Variable) line_kappa[e] = 0.0;
        }
      }
      for (std::size_t k = 0; k < padded; ++k) {
        own_u[k] = k < length ? u[first + k] : 0.0;
        own_diagonal[k] = k < length ? diagonal_[first + k] : 0.0;
        if constexpr (Variable) own_kappa[k] = k < length ? kappa_[first + k] : 0.0;
      }
      const RunRows x{g1.data(),    g2.data(),        gather_offset_.data(), column_weight_.data(), columns,
                      own_u.data(), own_kappa.data(), own_diagonal.data(),   own_out.data()};
      run_rows<Variable ? Coefficient::variable : Coefficient::unit>(x, 0, padded);
      std::copy(own_out.begin(), own_out.begin() + static_cast<std::ptrdiff_t>(length), out.begin() + static_cast<std::ptrdiff_t>(first));
    }
  });
}

void StencilOperator::apply(const std::vector<double>& u, std::vector<double>& out) const { apply_rows(u, out, 0, points_.size()); }

void StencilOperator::apply_rows(const std::vector<double>& u, std::vector<double>& out, std::size_t first, std::size_t last) const {
  const std::size_t n = points_.size();
  if (u.size() != n)
    throw ParameterError("operator applied to " + std::to_string(u.size()) + " values for " + std::to_string(n) + " points");
  if (&u == &out) throw ParameterError("operator applied in place (out is u); pass a separate output vector");
  // Runs never cross a grid line, so rows that begin a line begin a run.
  auto run_at = [&](std::size_t row) {
    const auto it = std::lower_bound(runs_.begin(), runs_.end(), row,
                                     [](const Run& run, std::size_t r) { return static_cast<std::size_t>(run.first) < r; });
    if (row > n || (row < n && (it == runs_.end() || static_cast<std::size_t>(it->first) != row)))
      throw ParameterError("operator rows from " + std::to_string(first) + " to " + std::to_string(last) +
                           ": a bound is not the first point of a grid line (or beyond the " + std::to_string(n) + " points)");
    return static_cast<std::size_t>(it - runs_.begin());
  };
  const std::size_t r0 = run_at(first), r1 = run_at(last);
  if (first > last) throw ParameterError("operator rows from " + std::to_string(first) + " to " + std::to_string(last) + ": empty range");
  out.resize(n);
  if (kappa_.empty())
    volume_factor_.empty() ? apply_runs<false, false>(u, out, r0, r1) : apply_runs<false, true>(u, out, r0, r1);
  else
    volume_factor_.empty() ? apply_runs<true, false>(u, out, r0, r1) : apply_runs<true, true>(u, out, r0, r1);
  // The runs read every neighbour that is a point; a cut pair's term comes off again, row by row
  // in column order (the same bits for any thread count).
  const auto [c0, c1] = cuts_of(first, last);
  for (std::size_t k = c0; k < c1; ++k)
    out[static_cast<std::size_t>(cut_[k].row)] -= cut_value_[k] * u[static_cast<std::size_t>(cut_[k].column)];
}

void StencilOperator::second_moments(const std::vector<double>& a, const std::vector<std::uint8_t>& wanted,
                                     std::array<std::vector<double>, 6>& out) const {
  const std::size_t n = points_.size(), lines = lines_.size(), columns = column_offset_.size();
  if (a.size() != n || (!wanted.empty() && wanted.size() != n))
    throw ParameterError("second moments of " + std::to_string(a.size()) + " values (" + std::to_string(wanted.size()) +
                         " row flags) for " + std::to_string(n) + " points");
  // Per column: w_o h² o_p o_q in the order xx, xy, xz, yy, yz, zz.
  constexpr int kPairs[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
  const double h2 = points_.nodes.grid.spacing * points_.nodes.grid.spacing;
  std::vector<double> factor(columns * 6);
  for (std::size_t t = 0; t < columns; ++t) {
    const StencilOffset& o = stencil_.offsets[static_cast<std::size_t>(column_offset_[t])];
    for (std::size_t c = 0; c < 6; ++c) factor[t * 6 + c] = o.weight * h2 * o.offset[kPairs[c][0]] * o.offset[kPairs[c][1]];
  }
  for (auto& component : out) component.assign(n, 0.0);
  auto is_wanted = [&](std::size_t i, std::size_t count) {
    return wanted.empty() || std::any_of(wanted.begin() + static_cast<std::ptrdiff_t>(i),
                                         wanted.begin() + static_cast<std::ptrdiff_t>(i + count), [](std::uint8_t w) { return w != 0; });
  };
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, runs_.size(), 8), [&](const auto& range) {
    std::vector<std::size_t> start(lines), base(columns);
    std::vector<std::int32_t> window;
    std::vector<double> values;
    double sum[6][4];
    for (std::size_t r = range.begin(); r != range.end(); ++r) {
      const Run& run = runs_[r];
      const auto first = static_cast<std::size_t>(run.first), length = static_cast<std::size_t>(run.length);
      if (!is_wanted(first, length)) continue;
      const std::size_t size = window_starts(run.length, start.data());
      window.resize(size);
      window_indices(r, start.data(), size, window.data());
      values.assign(size + 4, 0.0);  // a_j V_j/h^d, 0 where the node is not a point; padded for the last block of 4 rows
      for (std::size_t e = 0; e < size; ++e)
        if (const std::int32_t j = window[e]; j >= 0)
          values[e] = a[static_cast<std::size_t>(j)] * (volume_factor_.empty() ? 1.0 : volume_factor_[static_cast<std::size_t>(j)]);
      for (std::size_t t = 0; t < columns; ++t)
        base[t] = start[static_cast<std::size_t>(column_line_[t])] + static_cast<std::size_t>(column_shift_[t]);
      for (std::size_t k = 0; k < length; k += 4) {
        const std::size_t rows = std::min<std::size_t>(4, length - k);
        if (!is_wanted(first + k, rows)) continue;
        moment_block_best(values.data() + k, base.data(), factor.data(), columns, &sum[0][0]);
        for (std::size_t c = 0; c < 6; ++c)
          for (std::size_t lane = 0; lane < rows; ++lane) out[c][first + k + lane] = sum[c][lane];
      }
    }
  });
  // Cut pairs are missing neighbours: their terms come off the wanted rows.
  for (std::size_t k = 0; k < cut_.size(); ++k) {
    const auto i = static_cast<std::size_t>(cut_[k].row), j = static_cast<std::size_t>(cut_[k].column);
    if (!wanted.empty() && wanted[i] == 0) continue;
    const StencilOffset& o = stencil_.offsets[static_cast<std::size_t>(cut_[k].offset)];
    const double value = a[j] * (volume_factor_.empty() ? 1.0 : volume_factor_[j]) * o.weight * h2;
    for (std::size_t c = 0; c < 6; ++c) out[c][i] -= value * o.offset[kPairs[c][0]] * o.offset[kPairs[c][1]];
  }
}

void StencilOperator::assemble(SparseRowMatrix& a) const {
  const std::size_t n = points_.size(), lines = lines_.size(), columns = column_offset_.size();
  a.resize(static_cast<std::int64_t>(n), static_cast<std::int64_t>(n));           // keeps a's storage
  const auto nnz = static_cast<std::size_t>(neighbour_count_) + cut_.size() + n;  // cut pairs stay in the pattern
  a.resizeNonZeros(static_cast<std::int64_t>(nnz));
  std::int64_t* outer = a.outerIndexPtr();
  std::int64_t* inner = a.innerIndexPtr();
  double* value = a.valuePtr();
  advise_huge_pages(inner, nnz * sizeof(std::int64_t));
  advise_huge_pages(value, nnz * sizeof(double));
  // Two passes over the runs: row lengths (then their prefix sum), then the rows in column order
  // with the diagonal in place.
  auto for_each_run = [&](auto&& body) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, runs_.size(), 16), [&](const auto& range) {
      std::vector<std::size_t> start(lines);
      std::vector<std::int32_t> window;
      for (std::size_t r = range.begin(); r != range.end(); ++r) {
        const std::size_t size = window_starts(runs_[r].length, start.data());
        window.resize(size);
        window_indices(r, start.data(), size, window.data());
        body(runs_[r], start.data(), window.data());
      }
    });
  };
  outer[0] = 0;
  for_each_run([&](const Run& run, const std::size_t* start, const std::int32_t* window) {
    for (std::int32_t k = 0; k < run.length; ++k) {
      std::int64_t count = 1;
      for (std::size_t t = 0; t < columns; ++t)
        count += window[start[static_cast<std::size_t>(column_line_[t])] + static_cast<std::size_t>(k + column_shift_[t])] >= 0 ? 1 : 0;
      outer[run.first + k + 1] = count;
    }
  });
  for (std::size_t i = 0; i < n; ++i) outer[i + 1] += outer[i];
  const bool simple = kappa_.empty() && volume_factor_.empty();
  for_each_run([&](const Run& run, const std::size_t* start, const std::int32_t* window) {
    for (std::int32_t k = 0; k < run.length; ++k) {
      const auto i = static_cast<std::size_t>(run.first + k);
      auto at = static_cast<std::size_t>(outer[i]);
      bool placed = false;
      for (std::size_t t = 0; t < columns; ++t) {
        const std::int32_t j = window[start[static_cast<std::size_t>(column_line_[t])] + static_cast<std::size_t>(k + column_shift_[t])];
        if (j < 0) continue;
        if (!placed && static_cast<std::size_t>(j) > i) {  // columns ascend: the diagonal goes before the first j > i
          inner[at] = static_cast<std::int64_t>(i);
          value[at++] = diagonal_[i];
          placed = true;
        }
        inner[at] = j;
        value[at++] = simple ? column_weight_[t] : coefficient(i, static_cast<std::size_t>(j), static_cast<std::size_t>(column_offset_[t]));
      }
      if (!placed) {
        inner[at] = static_cast<std::int64_t>(i);
        value[at] = diagonal_[i];
      }
    }
  });
  // Cut pairs stay in the pattern, as zeros (the diagonal already left them out).
  for (const CutPair& c : cut_) {
    std::int64_t* const row = inner + outer[c.row];
    std::int64_t* const at = std::lower_bound(row, inner + outer[c.row + 1], static_cast<std::int64_t>(c.column));
    value[at - inner] = 0.0;
  }
}

SparseRowMatrix StencilOperator::assemble() const {
  SparseRowMatrix a;
  assemble(a);
  return a;
}

double StencilOperator::mass_of_apply(const std::vector<double>& u) const {
  std::vector<double> lu;
  apply(u, lu);
  double mass = 0.0;
  for (std::size_t i = 0; i < lu.size(); ++i) mass += points_.volume[i] * lu[i];
  return mass;
}

std::size_t StencilOperator::storage_bytes() const {
  return sizeof(*this) + points_.nodes.nodes.size() * sizeof(std::int64_t) + points_.volume.size() * sizeof(double) +
         stencil_.offsets.size() * sizeof(StencilOffset) + kappa_.size() * sizeof(double) + volume_factor_.size() * sizeof(double) +
         diagonal_.size() * sizeof(double) + lines_.size() * sizeof(Line) +
         column_offset_.size() * (4 * sizeof(std::int32_t) + sizeof(double)) + runs_.size() * sizeof(Run) +
         segment_begin_.size() * sizeof(std::int32_t) + segments_.size() * sizeof(Segment) +
         cut_.size() * (sizeof(CutPair) + sizeof(double));
}

}  // namespace nlgeo
