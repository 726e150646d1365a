#include "nonlocal/stencil_operator.hpp"

#include <tbb/parallel_for.h>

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
  std::vector<std::int64_t> count(n + 1, 0);
  // Two passes (count, fill) over rows in parallel; each row's entries are in stencil order.
  auto neighbours_of = [&](std::size_t i, auto&& emit) {
    const Coord c = points_.nodes.coord(i);
    for (std::size_t o = 0; o < stencil_.offsets.size(); ++o) {
      const auto& off = stencil_.offsets[o].offset;
      const std::int64_t j = points_.nodes.find({c[0] + off[0], c[1] + off[1], c[2] + off[2]});
      if (j >= 0) emit(j, o);
    }
  };
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      std::int64_t k = 0;
      neighbours_of(i, [&](std::int64_t, std::size_t) { ++k; });
      count[i + 1] = k;
    }
  });
  row_begin_.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    row_begin_[i + 1] = row_begin_[i] + count[i + 1];
    interior_rows_ += count[i + 1] == static_cast<std::int64_t>(stencil_.offsets.size()) ? 1 : 0;
  }
  neighbour_.resize(static_cast<std::size_t>(row_begin_[n]));
  offset_index_.resize(neighbour_.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      auto k = static_cast<std::size_t>(row_begin_[i]);
      neighbours_of(i, [&](std::int64_t j, std::size_t o) {
        neighbour_[k] = static_cast<std::int32_t>(j);
        offset_index_[k] = static_cast<std::int16_t>(o);
        ++k;
      });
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
