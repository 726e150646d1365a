// The `sdf` job: mesh → preparation (check, orientation, buried faces) → band → curvature →
// boundary layer and phase field → area identity and warnings. `nlgeo sdf` writes its outputs.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include <nlgeo/geometry/boundary_layer.hpp>
#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/mesh_preparation.hpp>
#include <nlgeo/geometry/surface_domain.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>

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
  /// What the mesh stands for: flat (the polyhedron: the distance to the mesh itself, the
  /// default), smooth (the smooth surface through its vertices, geometry/smooth_surface) or
  /// automatic (smooth for a closed, consistently oriented mesh with the exact backend).
  SurfaceChoice surface = SurfaceChoice::flat;
  double crease_angle = 30.0;
  BoundaryLayerOptions layer{};
  PhaseField phase = PhaseField::clamp;
  /// Fields to compute: sdf, normal, closest, layer, phase, region, curvature. Empty: the
  /// default of the backend (default_sdf_fields).
  std::vector<std::string> fields;
  /// Curvature Jacobian for the corrected area identity (needs closest points).
  bool curvature = true;
  /// Mesh preparation: repair (as check --repair) and the self-intersection test.
  MeshPreparationOptions preparation{};
  /// The mesh as messages name it.
  std::string name = "mesh";
  /// Called between stages ("the signed distance", "the smooth surface", "the curvature") and from
  /// the exact distances' workers with where the job is; throws to stop the job (Ctrl-C,
  /// SIGTERM). Empty: never stopped.
  ProgressFn progress;
};

/// The job's products.
struct SdfResult {
  PreparedMesh prepared;
  DistanceBand band;
  /// Per-node fields over band.active, by name (normal/closest have 3 components).
  std::vector<GridField> fields;
  AreaIdentity area;
  /// The same warnings `nlgeo solve` gives: mesh defects and changes, thin walls, layer area.
  std::vector<std::string> warnings;
  nlohmann::json report;
};

/// Valid field names, for help text and validation.
const std::vector<std::string>& sdf_field_names();

/// The fields written when none are asked for: sdf, normal, layer, phase, and region with the
/// exact backend (only it knows each node's closest triangle).
std::vector<std::string> default_sdf_fields(DistanceBackend backend);

/// Runs the job on a loaded mesh. @throw ParameterError / InputError with actionable messages.
SdfResult run_sdf(TriangleMesh mesh, SdfSettings settings);

}  // namespace nlgeo::app
