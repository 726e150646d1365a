// Uniform grids in 1D, 2D and 3D and sparse sets of their active nodes.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlgeo/geometry/vec3.hpp>

namespace nlgeo {

/// Integer node coordinates (i, j, k); unused axes are 0.
using Coord = std::array<int, 3>;

/// A uniform grid of nodes x_ijk = origin + h * (i, j, k), 0 <= i < dims[0] etc.
///
/// `dimension` is 1, 2 or 3; unused axes have dims 1 and origin 0. Nodes are voxel centres when
/// the grid comes from a distance band (OpenVDB's convention: voxel ijk is centred at h * ijk).
struct UniformGrid {
  /// Spatial dimension: 1, 2 or 3 (the axes beyond it have one node at coordinate 0).
  int dimension = 3;
  /// World position of node (0, 0, 0).
  Vec3 origin{0.0, 0.0, 0.0};
  /// Spacing h between neighbouring nodes, world units.
  double spacing = 1.0;
  /// Node count per axis.
  std::array<int, 3> dims{1, 1, 1};

  /// Total number of nodes.
  std::int64_t node_count() const { return static_cast<std::int64_t>(dims[0]) * dims[1] * dims[2]; }
  /// Linear index, x fastest (VTK ImageData point order).
  std::int64_t linear_index(const Coord& c) const {
    return c[0] + static_cast<std::int64_t>(dims[0]) * (c[1] + static_cast<std::int64_t>(dims[1]) * c[2]);
  }
  /// Inverse of linear_index.
  Coord coord(std::int64_t linear) const {
    const std::int64_t nx = dims[0], ny = dims[1];
    return {static_cast<int>(linear % nx), static_cast<int>((linear / nx) % ny), static_cast<int>(linear / (nx * ny))};
  }
  /// World position of node c.
  Vec3 position(const Coord& c) const { return {origin[0] + spacing * c[0], origin[1] + spacing * c[1], origin[2] + spacing * c[2]}; }
  /// True when c lies inside the grid.
  bool contains(const Coord& c) const { return c[0] >= 0 && c[1] >= 0 && c[2] >= 0 && c[0] < dims[0] && c[1] < dims[1] && c[2] < dims[2]; }
  /// Volume (length, area) of one cell: h^dimension.
  double cell_volume() const;
};

/// The active nodes of a grid, stored sparsely as sorted linear indices, so memory follows the
/// band or the domain, not the bounding box. Fields over the active nodes are plain arrays aligned
/// with `nodes` (entry a belongs to node nodes[a]).
struct ActiveSet {
  /// The full grid the active nodes belong to (their linear indices refer to it).
  UniformGrid grid;
  /// Sorted, unique linear indices of the active nodes.
  std::vector<std::int64_t> nodes;

  /// Number of active nodes (the length of every field aligned with `nodes`).
  std::size_t size() const { return nodes.size(); }
  /// Coordinates of active entry a.
  Coord coord(std::size_t a) const { return grid.coord(nodes[a]); }
  /// World position of active entry a.
  Vec3 position(std::size_t a) const { return grid.position(coord(a)); }
  /// Active entry of node c, or −1 when c is inactive or outside the grid (binary search).
  std::int64_t find(const Coord& c) const;
  /// As find, for a node near active entry `from` (a neighbour of it): the search runs only over
  /// the entries between the two linear indices (nodes are sorted and distinct), so it stays in
  /// the cache lines the neighbouring rows read.
  /// @param c    node coordinates to look up (any; outside the grid gives −1).
  /// @param from an active entry (< size()).
  /// @return the active entry of c, or −1.
  std::int64_t find_near(const Coord& c, std::size_t from) const;
};

/// The position of the first entry ≥ `key` in sorted, distinct `keys` (keys.size() when none),
/// searching only the entries it can lie in given a nearby entry: |position − near| ≤
/// |key − keys[near]| (near is clamped to the last entry). Local, cache-friendly lookups of grid
/// neighbours, and of a grid row's run of consecutive keys.
std::size_t lower_bound_near(const std::vector<std::int64_t>& keys, std::int64_t key, std::size_t near);

/// The index of `key` in sorted, distinct `keys`, or −1 (lower_bound_near's search).
std::int64_t find_sorted_near(const std::vector<std::int64_t>& keys, std::int64_t key, std::size_t near);

/// A named field over the active nodes of an ActiveSet: `components` values per node (1 scalar,
/// 3 vector), node-major. `single_precision` asks writers to store Float32.
struct GridField {
  /// Field name as written to the output file (VTK array / VDB grid name).
  std::string name;
  /// Values per node: 1 for a scalar, 3 for a vector.
  int components = 1;
  /// components × active.size() values, node-major (the components of node a at a·components ...).
  std::vector<double> values;
  /// Ask writers to store the field as Float32 instead of Float64.
  bool single_precision = false;
};

/// Expands a sparse field to all grid nodes (x fastest), filling inactive nodes with `fill`.
/// Used for dense exports; the result has grid.node_count() * field.components entries.
std::vector<double> expand_to_dense(const ActiveSet& active, const GridField& field, double fill);

}  // namespace nlgeo
