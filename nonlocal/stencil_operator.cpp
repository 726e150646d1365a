#include "nonlocal/stencil_operator.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "geometry/errors.hpp"

namespace nlgeo {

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

StencilOperator::StencilOperator(const PointSet& points, const Stencil& stencil, std::vector<double> kappa)
    : points_(points), stencil_(stencil), kappa_(std::move(kappa)) {
  const UniformGrid& g = points_.nodes.grid;
  if (g.dimension != stencil_.dimension || std::abs(g.spacing - stencil_.spacing) > 1e-12 * g.spacing) {
    std::ostringstream msg;
    msg << "the stencil (dimension " << stencil_.dimension << ", h = " << stencil_.spacing << ") does not match the points (dimension "
        << g.dimension << ", h = " << g.spacing << ")";
    throw ParameterError(msg.str());
  }
  if (!kappa_.empty() && kappa_.size() != points_.size())
    throw ParameterError("kappa has " + std::to_string(kappa_.size()) + " values for " + std::to_string(points_.size()) + " points");
  for (double k : kappa_)
    if (!(k > 0.0) || !std::isfinite(k))
      throw ParameterError("the diffusion coefficient kappa must be positive everywhere, got " + std::to_string(k));
  if (points_.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw ParameterError("too many points for 32-bit neighbour indices");

  const std::size_t n = points_.size();
  const std::size_t m = stencil_.offsets.size();
  const std::vector<std::int64_t>& nodes = points_.nodes.nodes;
  // Neighbour j of row i through offset o has linear index L_i + Δ_o. Along a block of rows the
  // targets of one offset increase with i, so one binary search per (block, offset) and a forward
  // walk find them all: O(rows · offsets) without a search per neighbour. The block's table
  // (rows × offsets) is small; rows then take their neighbours in stencil order.
  std::vector<std::int64_t> delta(m);
  for (std::size_t o = 0; o < m; ++o) {
    const auto& off = stencil_.offsets[o].offset;
    delta[o] = off[0] + static_cast<std::int64_t>(g.dims[0]) * (off[1] + static_cast<std::int64_t>(g.dims[1]) * off[2]);
  }
  constexpr std::size_t kBlock = 2048;
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<std::vector<std::int32_t>> block_neighbours(blocks);
  std::vector<std::vector<std::int16_t>> block_offsets(blocks);
  std::vector<std::int64_t> count(n, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks), [&](const auto& range) {
    std::vector<std::int32_t> table;
    for (std::size_t block = range.begin(); block != range.end(); ++block) {
      const std::size_t begin = block * kBlock, end = std::min(n, begin + kBlock), rows = end - begin;
      table.assign(rows * m, -1);
      for (std::size_t o = 0; o < m; ++o) {
        const auto& off = stencil_.offsets[o].offset;
        auto it = std::lower_bound(nodes.begin(), nodes.end(), nodes[begin] + delta[o]);
        for (std::size_t r = 0; r < rows; ++r) {
          const std::int64_t target = nodes[begin + r] + delta[o];
          while (it != nodes.end() && *it < target) ++it;
          if (it == nodes.end()) break;
          if (*it != target) continue;
          const Coord c = g.coord(nodes[begin + r]);  // reject matches that wrap around a grid edge
          if (!g.contains({c[0] + off[0], c[1] + off[1], c[2] + off[2]})) continue;
          table[r * m + o] = static_cast<std::int32_t>(it - nodes.begin());
        }
      }
      auto& nb = block_neighbours[block];
      auto& ob = block_offsets[block];
      nb.clear();
      ob.clear();
      for (std::size_t r = 0; r < rows; ++r) {
        for (std::size_t o = 0; o < m; ++o) {
          if (table[r * m + o] < 0) continue;
          nb.push_back(table[r * m + o]);
          ob.push_back(static_cast<std::int16_t>(o));
          ++count[begin + r];
        }
      }
    }
  });
  row_begin_.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    row_begin_[i + 1] = row_begin_[i] + count[i];
    interior_rows_ += count[i] == static_cast<std::int64_t>(m) ? 1 : 0;
  }
  neighbour_.resize(static_cast<std::size_t>(row_begin_[n]));
  offset_index_.resize(neighbour_.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks), [&](const auto& range) {
    for (std::size_t block = range.begin(); block != range.end(); ++block) {
      const auto first = static_cast<std::size_t>(row_begin_[block * kBlock]);
      std::copy(block_neighbours[block].begin(), block_neighbours[block].end(), neighbour_.begin() + static_cast<std::ptrdiff_t>(first));
      std::copy(block_offsets[block].begin(), block_offsets[block].end(), offset_index_.begin() + static_cast<std::ptrdiff_t>(first));
    }
  });
}

void StencilOperator::apply(const std::vector<double>& u, std::vector<double>& out) const {
  const std::size_t n = points_.size();
  if (u.size() != n) throw ParameterError("operator applied to " + std::to_string(u.size()) + " values for " + std::to_string(n) + " points");
  out.resize(n);
  const bool variable = !kappa_.empty();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 2048), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      double sum = 0.0;
      const double ki = variable ? kappa_[i] : 1.0;
      for (auto k = static_cast<std::size_t>(row_begin_[i]); k < static_cast<std::size_t>(row_begin_[i + 1]); ++k) {
        const auto j = static_cast<std::size_t>(neighbour_[k]);
        const double psi = variable ? ki + kappa_[j] : 2.0;
        sum += psi * stencil_.offsets[static_cast<std::size_t>(offset_index_[k])].weight * (u[j] - u[i]);
      }
      out[i] = sum;
    }
  });
}

Eigen::SparseMatrix<double, Eigen::RowMajor, std::int64_t> StencilOperator::assemble() const {
  const std::size_t n = points_.size();
  Eigen::SparseMatrix<double, Eigen::RowMajor, std::int64_t> a(static_cast<std::int64_t>(n), static_cast<std::int64_t>(n));
  a.resizeNonZeros(static_cast<std::int64_t>(neighbour_.size() + n));
  std::int64_t* outer = a.outerIndexPtr();
  std::int64_t* inner = a.innerIndexPtr();
  double* value = a.valuePtr();
  for (std::size_t i = 0; i <= n; ++i) outer[i] = row_begin_[i] + static_cast<std::int64_t>(i);  // + one diagonal per row
  const bool variable = !kappa_.empty();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      auto out = static_cast<std::size_t>(outer[i]);
      const double ki = variable ? kappa_[i] : 1.0;
      double diagonal = 0.0;
      std::size_t diagonal_at = 0;
      bool placed = false;
      for (auto k = static_cast<std::size_t>(row_begin_[i]); k < static_cast<std::size_t>(row_begin_[i + 1]); ++k) {
        const auto j = static_cast<std::size_t>(neighbour_[k]);
        if (!placed && j > i) {  // neighbours come in ascending index order: the diagonal goes here
          diagonal_at = out++;
          placed = true;
        }
        const double w = (variable ? ki + kappa_[j] : 2.0) * stencil_.offsets[static_cast<std::size_t>(offset_index_[k])].weight;
        inner[out] = static_cast<std::int64_t>(j);
        value[out++] = w;
        diagonal -= w;
      }
      if (!placed) diagonal_at = out++;
      inner[diagonal_at] = static_cast<std::int64_t>(i);
      value[diagonal_at] = diagonal;
    }
  });
  return a;
}

double StencilOperator::mass_of_apply(const std::vector<double>& u) const {
  std::vector<double> lu;
  apply(u, lu);
  double mass = 0.0;
  for (std::size_t i = 0; i < lu.size(); ++i) mass += points_.volume[i] * lu[i];
  return mass;
}

}  // namespace nlgeo
