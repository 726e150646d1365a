// Fields on the solve job's output grid: dense arrays by name, the geometry fields of every node,
// and per-point values scattered onto the grid.
#pragma once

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

}  // namespace nlgeo::app
