// Fields on the solve job's output grid: dense arrays by name, the geometry fields of every node,
// and per-point values scattered onto the grid.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "apps/scene.hpp"
#include "geometry/surface_query.hpp"
#include "geometry/uniform_grid.hpp"
#include "geometry/vtk_writer.hpp"
#include "nonlocal/problem.hpp"

namespace nlgeo::app {

/// A named array of `components` values per node.
DenseArray dense(const std::string& name, int components, std::vector<double> values, DenseArray::Kind kind = DenseArray::Kind::Float64);

/// Geometry fields (sdf, normal, closest, region, phase, layer of a geometry-only scene) at every
/// node of `grid`, from one query each: those output.fields asks for.
std::vector<DenseArray> geometry_arrays(const Scene& scene, const DistanceField& field, const UniformGrid& grid, bool with_layer);

/// A per-point field scattered onto the grid, NaN at nodes that are not points (or not in `only`).
std::vector<double> scatter(const System& sys, const std::vector<double>& values, const std::vector<char>* only = nullptr);

/// Where a solve writes its fields: on the grid's box (dense .vti) or at the points (.vtp).
struct FieldLayout {
  const System* sys = nullptr;
  bool points = false;
  /// A per-point field as the layout stores it: scattered onto the box, or the points' own values
  /// (NaN where `only` is 0, when given).
  std::vector<double> place(const std::vector<double>& values, const std::vector<char>* only = nullptr) const;
  /// The geometry fields output.fields asks for (sdf, normal, closest, region, phase): at every
  /// box node from a query each (`field`), or at the points from the system's own samples.
  std::vector<DenseArray> geometry(const Scene& scene, const DistanceField& field) const;
  /// `stem`.vti or `stem`.vtp.
  std::string name(const std::string& stem) const { return stem + (points ? ".vtp" : ".vti"); }
  /// Writes `arrays` to `file` (named by name()) as ImageData on the box or PolyData of the points.
  void write(const std::filesystem::path& file, const std::vector<DenseArray>& arrays) const;
};

/// The layout output.format asks for (auto: vtp when the box has more than kDenseOutputNodes
/// nodes and more than 4 per point, so that a dense file would be large and mostly NaN; else vti).
FieldLayout field_layout(const Scene& scene, const System& sys);

}  // namespace nlgeo::app
