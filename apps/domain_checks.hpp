// Checks of a scene's data on the domain before any heavy work: a κ that is negative, or a source
// that is infinite, somewhere inside the part is found in a fraction of a second, named with its
// key and the point, instead of after the operator is built (or never: a NaN source solves to NaN).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "apps/expression.hpp"
#include "apps/scene.hpp"
#include "geometry/surface_query.hpp"
#include "geometry/uniform_grid.hpp"

namespace nlgeo::app {

/// One volume expression of the scene (over x, y, z, t) and what it must be.
struct VolumeData {
  const SceneExpression* scene = nullptr;
  const Expression* compiled = nullptr;
  /// κ: positive, not only finite.
  bool positive = false;
};

/// One boundary expression of one [[problem.boundary]] entry (over x, y, z, nx, ny, nz, t).
struct BoundaryData {
  const SceneExpression* scene = nullptr;
  const Expression* compiled = nullptr;
  /// At the closest boundary point and its normal (g, u_inf), or at the collar point outside
  /// within the horizon with its closest point's normal (value).
  bool collar = false;
  /// The entry: the data are checked only where a node's region maps to it.
  const SceneBoundary* entry = nullptr;
};

/// As check_on_domain, for boundary data: evaluated at time `t` for every grid node within h of Γ
/// (collar data: outside Γ within `delta`) whose region maps to its entry (`entry_of[region]`).
/// A g that reads u is not checked (its value depends on the solution).
/// @throw SceneError with the key, the value and the point, at the node of lowest index.
void check_on_boundary(const std::vector<BoundaryData>& data, const DistanceField& field, const UniformGrid& grid, double delta,
                       const std::vector<const SceneBoundary*>& entry_of, double t);

/// Evaluates every expression at time `t` at each node of `grid` inside the domain (s ≤ 0, from
/// `field`), in parallel. Constant expressions are evaluated once.
/// @throw SceneError naming the scene's file, line and key, the value and the point: at the node
///        of lowest index where a value is not finite (or, for κ, not positive).
void check_on_domain(const std::vector<VolumeData>& data, const DistanceField& field, const UniformGrid& grid, double t);

}  // namespace nlgeo::app
