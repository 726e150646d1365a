// The discrete nonlocal diffusion operator on a set of grid points (paper eq. 2 and 18):
//   (L u)_i = Σ_j ψ_ij w_{j−i} (u_j − u_i),  ψ_ij = κ_i + κ_j,
// over the neighbours j of i that are themselves points (Ω ∩ B_δ(x_i): the volume constraint),
// with the shared stencil weights w_o (nonlocal/stencil). Matrix-free: each row reads the one
// shared stencil.
#pragma once

#include <Eigen/SparseCore>
#include <cstdint>
#include <functional>
#include <vector>

#include "geometry/uniform_grid.hpp"
#include "nonlocal/stencil.hpp"

namespace nlgeo {

/// Points of the discretisation: the active nodes of a grid, each with its volume V_i.
struct PointSet {
  ActiveSet nodes;
  /// V_i, world units^d (h^d for full cells).
  std::vector<double> volume;
  std::size_t size() const { return nodes.size(); }
};

/// The nodes of `grid` where s(x) < 0 (cell centres inside Ω), each with volume h^d.
/// @throw ParameterError when no node lies inside (h larger than the part).
PointSet points_inside(const UniformGrid& grid, const std::function<double(const Vec3&)>& signed_distance);

/// L_δ on a point set. Built once (neighbour table), applied many times; thread-safe apply.
class StencilOperator {
 public:
  /// @param points  the points (their grid's spacing and dimension must match the stencil's)
  /// @param stencil interior stencil (offsets within δ, weights, moment correction)
  /// @param kappa   κ_i > 0 per point, or empty for κ ≡ 1
  /// @throw ParameterError on a spacing/dimension mismatch or a non-positive κ.
  StencilOperator(const PointSet& points, const Stencil& stencil, std::vector<double> kappa = {});

  /// out = L u (out is resized). Each row sums its neighbours in stencil order: results do not
  /// depend on the thread count.
  void apply(const std::vector<double>& u, std::vector<double>& out) const;

  /// Σ_i V_i (L u)_i, which is zero to round-off because ψ_ij w_{j−i} V_i V_j is symmetric.
  double mass_of_apply(const std::vector<double>& u) const;

  /// The same operator as an assembled sparse matrix (row-major CSR, columns ascending, the
  /// diagonal −Σ_j ψ_ij w_{j−i} in place): (A u)_i equals apply(u)_i to round-off. A is exactly
  /// symmetric (ψ and the stencil weights are), so V A with uniform V is the symmetric form.
  /// Built straight from the neighbour table, no triplets.
  Eigen::SparseMatrix<double, Eigen::RowMajor, std::int64_t> assemble() const;

  /// Number of (i, j) neighbour pairs stored.
  std::int64_t neighbour_count() const { return static_cast<std::int64_t>(neighbour_.size()); }
  /// Points with every stencil neighbour inside (rows identical to the free-space stencil).
  std::int64_t interior_rows() const { return interior_rows_; }
  const PointSet& points() const { return points_; }

 private:
  PointSet points_;
  Stencil stencil_;
  std::vector<double> kappa_;
  // CSR over rows: row i's neighbours are neighbour_[row_begin_[i] .. row_begin_[i+1]), with the
  // stencil entry each came from (its weight).
  std::vector<std::int64_t> row_begin_;
  std::vector<std::int32_t> neighbour_;
  std::vector<std::int16_t> offset_index_;
  std::int64_t interior_rows_ = 0;
};

}  // namespace nlgeo
