// The `sdf` job: mesh → check → band → boundary layer, phase field, curvature → area identity.
// Shared by `nlgeo sdf` (which writes the outputs) and `nlgeo bench sdf` (which times it).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "geometry/boundary_layer.hpp"
#include "geometry/distance_band.hpp"
#include "geometry/mesh_check.hpp"
#include "geometry/triangle_mesh.hpp"

namespace nlgeo::app {

/// Everything the job needs, resolved (no "auto" left except where documented).
struct SdfSettings {
  double voxel = 0.0;
  /// Band half-width in world units; ≤ 0 means derive it: max(ε·support(layer), δ) + 2 voxels.
  double band = 0.0;
  /// Nonlocal horizon δ the band must also cover (0: none), world units.
  double horizon = 0.0;
  DistanceBackend backend = DistanceBackend::exact;
  SignSource sign = SignSource::automatic;
  BoundaryLayerOptions layer{};
  PhaseField phase = PhaseField::clamp;
  /// Fields to compute: sdf, normal, closest, layer, phase, region, curvature.
  std::vector<std::string> fields{"sdf", "normal", "layer", "phase", "region"};
  /// Curvature Jacobian for the corrected area identity (needs closest points).
  bool curvature = true;
  bool self_intersections = true;
};

/// The job's products.
struct SdfResult {
  MeshReport mesh_report;
  DistanceBand band;
  /// Per-node fields over band.active, by name (normal/closest have 3 components).
  std::vector<GridField> fields;
  AreaIdentity area;
  nlohmann::json report;
};

/// Valid field names, for help text and validation.
const std::vector<std::string>& sdf_field_names();

/// Runs the job on a loaded mesh. @throw ParameterError / InputError with actionable messages.
SdfResult run_sdf(const TriangleMesh& mesh, SdfSettings settings);

}  // namespace nlgeo::app
