// Fields on the solve job's output grid: dense arrays by name, the geometry fields of every node,
// and per-point values scattered onto the grid.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlgeo/geometry/surface_query.hpp>
#include <nlgeo/geometry/uniform_grid.hpp>
#include <nlgeo/geometry/vtk_writer.hpp>
#include <nlgeo/nonlocal/problem.hpp>

#include "apps/common/scene.hpp"

namespace nlgeo::app {

/// A named array of `components` values per node.
DenseArray dense(const std::string& name, int components, std::vector<double> values, DenseArray::Kind kind = DenseArray::Kind::Float64);

/// Geometry fields (sdf, normal, closest, region, phase, layer of a geometry-only scene) at every
/// node of `grid`, from one query each: those output.fields asks for.
std::vector<DenseArray> geometry_arrays(const Scene& scene, const DistanceField& field, const UniformGrid& grid, bool with_layer);

/// A per-point field scattered onto the grid, NaN at nodes that are not points (or not in `only`).
std::vector<double> scatter(const System& sys, const std::vector<double>& values, const std::vector<char>* only = nullptr);

/// Where a solve writes its fields: on the grid's box (dense .vti) or at the points (.vtp); for an
/// MPI run of P > 1 ranks as P pieces, one per rank's slab (stem_pR.vti or .vtp), under a parallel
/// header (stem.pvti or .pvtp) that ParaView opens as one dataset.
struct FieldLayout {
  const System* sys = nullptr;
  bool points = false;
  /// The ranks' slabs (nonlocal/distributed: slab_starts), or empty for one file.
  std::vector<std::size_t> slabs;
  /// A distributed system (System::part): this rank's piece, the z-planes piece_first ..
  /// piece_last of the box (its slab and the next slab's first plane, shared), which this rank
  /// writes; rank 0 writes the parallel header too. Arrays are the piece's.
  int piece_first = 0, piece_last = -1;
  bool distributed() const { return sys->part.distributed(); }
  /// The box's z-planes of this rank's piece (the whole box when not distributed).
  UniformGrid piece_grid() const;
  /// A per-point field as the layout stores it: scattered onto the box, or the points' own values
  /// (NaN where `only` is 0, when given).
  std::vector<double> place(const std::vector<double>& values, const std::vector<char>* only = nullptr) const;
  /// The geometry fields output.fields asks for (sdf, normal, closest, region, phase): at every
  /// box node from a query each (`field`), or at the points from the system's own samples.
  std::vector<DenseArray> geometry(const Scene& scene, const DistanceField& field) const;
  /// `stem`.vti or `stem`.vtp (.pvti, .pvtp in pieces).
  std::string name(const std::string& stem) const {
    return stem + (slabs.empty() && !distributed() ? "." : ".p") + (points ? "vtp" : "vti");
  }
  /// Writes `arrays` as name(stem): ImageData on the box or PolyData of the points, in pieces when
  /// there are slabs; `path_of(file)` says where each file goes (the staging directory).
  void write(const std::function<std::filesystem::path(const std::string&)>& path_of, const std::string& stem,
             const std::vector<DenseArray>& arrays) const;

 private:
  void write_piece(const std::function<std::filesystem::path(const std::string&)>& path_of, const std::string& stem,
                   const std::vector<DenseArray>& arrays) const;
  /// The points this layout writes: the owned ones of a distributed system, else all.
  std::pair<std::size_t, std::size_t> written() const;
};

/// The layout output.format asks for (auto: vtp when the box has more than kDenseOutputNodes
/// nodes and more than 4 per point, so that a dense file would be large and mostly NaN; else vti).
FieldLayout field_layout(const Scene& scene, const System& sys);

}  // namespace nlgeo::app
