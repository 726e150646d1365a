// The planner (docs/design.md section 3): from a scene's outputs, formulation and data, the stages a run
// needs, which it skips and why, and how wide the narrow band must be.
#pragma once

#include <string>
#include <vector>

#include <nlgeo/nonlocal/problem.hpp>

#include "apps/common/scene.hpp"

namespace nlgeo {
struct MeshReport;
}

namespace nlgeo::app {

/// The stages of a run, in pipeline order (report.json's `stages` lists every one, run or
/// skipped, with seconds and counts).
enum class Stage {
  mesh_load,
  mesh_check,
  region_rules,
  signed_distance,
  smooth_surface,
  closest_points,
  curvature,
  feature_size,
  points,
  op,
  boundary_layer,
  nonlocal_average,
  steady_solve,
  time_stepping,
  time_series,
  diagnostics,
  errors,
  output,
};

/// Every stage, in pipeline order.
const std::vector<Stage>& all_stages();

/// The stage's name in report.json ("mesh-load", "signed-distance", ...): the one place it is spelled.
const std::string& to_string(Stage stage);

/// One stage of the pipeline, in pipeline order.
struct PlannedStage {
  Stage stage = Stage::mesh_load;
  std::string name;  ///< to_string(stage)
  bool run = false;
  /// Why it runs or is skipped, in the user's words ("g is constant along the boundary").
  std::string reason;
};

struct Plan {
  /// Geometry from a mesh (load, check, narrow band) or an analytic shape (exact queries).
  bool mesh = false;
  /// The scene has a [problem].
  bool problem = false;
  /// Points, operator and boundary layer are built: a [problem] whose outputs need the solution,
  /// the layer or κ.
  bool system = false;
  /// The solution is computed (steady solve or time stepping, diagnostics): a [problem] whose
  /// output.fields show the solution or its error. Outputs decide, not the [problem] alone.
  bool solve = false;
  bool transient = false;
  /// Transient frames are written (a .pvd time series is allocated).
  bool time_series = false;
  /// Closest points (and closest triangles, hence regions) stored in the band.
  bool closest_points = false;
  /// Boundary data differ between regions, so each node needs its region.
  bool regions = false;
  /// Mesh curvature at the closest points (the kernel layer's Jacobian correction).
  bool curvature = false;
  /// vc-nonlocal's averaging of g̃ over B_μ.
  bool nonlocal_average = false;
  /// Errors against problem.exact.
  bool errors = false;
  /// Half width of the narrow band, world units: every node with |s| below it gets an exact
  /// distance. The widest reader of s plus two voxels (see make_plan).
  double band_half_width = 0.0;
  /// How far from Γ the discretisation reads s, before the margin, and what sets it.
  double band_reach = 0.0;
  std::string band_reason;
  std::vector<PlannedStage> stages;

  /// The planned entry of `stage`. @throw std::out_of_range when there is none.
  const PlannedStage& stage(Stage stage) const;
  /// The same by report name ("curvature"). @throw std::out_of_range when there is none.
  const PlannedStage& stage(const std::string& name) const;
};

/// Whether output.fields lists `field`.
bool wants(const Scene& scene, const std::string& field);

/// The scene's [problem] and [discretization] options as nonlocal's spec: formulation, h, δ,
/// kernel, layer, ε, σ, the corrections, phase field and μ (the scene holds them typed). The
/// data (κ, f, g, u*) and the boundary conditions are the solve job's (apps/common/scene_data.hpp).
ProblemSpec problem_spec(const Scene& scene);

/// Plans a run. `mesh` (optional) refines it once the mesh is checked: a mesh with defects keeps
/// its closest triangles so the report can say which points the defects touch.
/// Pure: builds no geometry, only compiles the boundary expressions to see what they read.
Plan make_plan(const Scene& scene, const MeshReport* mesh = nullptr);

}  // namespace nlgeo::app
