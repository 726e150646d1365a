// Checks of a scene's data where they will be evaluated, before any heavy work: a κ that is
// negative or a source that is infinite somewhere inside the part, or a u∞ that is NaN on part
// of the boundary, is found in a fraction of a second and named with its key and the point,
// instead of after the operator is built (or never: a NaN source solves to NaN).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlgeo/geometry/surface_query.hpp>
#include <nlgeo/geometry/uniform_grid.hpp>

#include "apps/common/expression.hpp"
#include "apps/common/scene.hpp"

namespace nlgeo::app {

/// One volume expression of the scene (over x, y, z, t) and what it must be.
struct VolumeData {
  const SceneExpression* scene = nullptr;
  const Expression* compiled = nullptr;
  /// κ: positive, not only finite.
  bool positive = false;
};

/// One boundary expression of one [[problem.boundary]] entry (over x, y, z, nx, ny, nz, t, and u
/// for a flux).
struct BoundaryData {
  const SceneExpression* scene = nullptr;
  const Expression* compiled = nullptr;
  /// At the closest boundary point and its normal (g, u_inf), or at the collar point outside
  /// within the horizon with its closest point's normal (value).
  bool collar = false;
  /// The entry: the data are checked only where a node's region maps to it.
  const SceneBoundary* entry = nullptr;
};

/// Where the data are evaluated: the nodes of `grid`, queried once each through `field`.
struct DataSites {
  const DistanceField* field = nullptr;
  const UniformGrid* grid = nullptr;
  /// How far outside Γ value collars reach (the horizon δ).
  double delta = 0.0;
  /// Boundary entry of each region id; empty when one entry holds everywhere.
  std::vector<const SceneBoundary*> entry_of;
};

/// Evaluates every expression at time `t` where it will be used, in one parallel pass over the
/// nodes: volume data at the nodes inside the domain (s ≤ 0), boundary data at the closest point
/// of the nodes within h of Γ (value: at the collar nodes outside within δ) whose region maps to
/// their entry. Constant expressions are evaluated once; a g that reads u is not checked (its
/// value depends on the solution).
/// @throw SceneError naming the scene's file, line and key, the value and the point: at the node
///        of lowest index where a value is not finite (or, for κ, not positive).
void check_scene_data(const std::vector<VolumeData>& volume, const std::vector<BoundaryData>& boundary, const DataSites& sites, double t);

}  // namespace nlgeo::app

namespace nlgeo::app {

/// Bytes this process may still allocate: /proc/meminfo's MemAvailable, lowered by a cgroup's
/// memory.max when one is set; 0 when neither can be read (then nothing is refused).
std::uint64_t available_memory_bytes();

/// A run whose grid is far too fine for this machine is refused before it allocates (instead of
/// being killed by the kernel's out-of-memory killer minutes later): at least `bytes` are
/// needed, `what` says for what ("5.2e8 band nodes and 3.6e9 points at h = 0.06"), `knob` is the
/// setting to raise ("discretization.h", "--voxel").
/// @throw ParameterError naming both sizes and the fix (a larger knob; the mesh's units).
void refuse_beyond_memory(double bytes, const std::string& what, const std::string& knob);

}  // namespace nlgeo::app
