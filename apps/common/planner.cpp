#include "apps/common/planner.hpp"

#include <algorithm>
#include <stdexcept>

#include <nlgeo/geometry/boundary_layer.hpp>
#include <nlgeo/geometry/mesh_check.hpp>

#include "apps/common/expression.hpp"

namespace nlgeo::app {
namespace {

/// Whether an expression varies along Γ: reads a coordinate of the closest point or the normal.
bool varies_along_boundary(const SceneExpression& e) {
  if (!e.given()) return false;
  const Expression compiled(e.text, boundary_variables());
  for (const char* v : {"x", "y", "z", "nx", "ny", "nz"})
    if (compiled.uses(v)) return true;
  return false;
}

bool vc(Formulation f) { return f == Formulation::vc_local || f == Formulation::vc_nonlocal; }

}  // namespace

bool wants(const Scene& scene, const std::string& field) {
  const auto& f = scene.output.fields;
  return std::find(f.begin(), f.end(), field) != f.end();
}

const std::vector<Stage>& all_stages() {
  static const std::vector<Stage> stages = [] {
    std::vector<Stage> out;
    for (int k = 0; k <= static_cast<int>(Stage::output); ++k) out.push_back(static_cast<Stage>(k));
    return out;
  }();
  return stages;
}

const std::string& to_string(Stage stage) {
  static const std::vector<std::string> names{"mesh-load",      "mesh-check",       "region-rules", "signed-distance", "smooth-surface",
                                              "closest-points", "curvature",        "feature-size", "points",          "operator",
                                              "boundary-layer", "nonlocal-average", "steady-solve", "time-stepping",   "time-series",
                                              "diagnostics",    "errors",           "output"};
  return names.at(static_cast<std::size_t>(stage));
}

const PlannedStage& Plan::stage(Stage stage) const { return this->stage(to_string(stage)); }

const PlannedStage& Plan::stage(const std::string& name) const {
  for (const PlannedStage& s : stages)
    if (s.name == name) return s;
  throw std::out_of_range("no stage named '" + name + "'");
}

ProblemSpec problem_spec(const Scene& scene) { return scene.spec; }

Plan make_plan(const Scene& scene, const MeshReport* mesh) {
  Plan plan;
  const ProblemSpec& disc = scene.spec;
  const SceneProblem& problem = scene.problem;
  plan.mesh = !scene.geometry.mesh.empty();
  plan.problem = scene.has_problem;
  plan.solve = plan.problem && (wants(scene, "solution") || wants(scene, "error"));
  plan.system = plan.solve || (plan.problem && (wants(scene, "layer") || wants(scene, "kappa")));
  plan.transient = plan.solve && scene.time.mode == TimeMode::transient;
  plan.time_series = plan.transient;
  plan.errors = plan.solve && problem.exact.given();
  plan.nonlocal_average = plan.system && disc.formulation == Formulation::vc_nonlocal;
  const bool kernel_layer = plan.system && vc(disc.formulation) && disc.layer == LayerChoice::kernel;
  plan.curvature = kernel_layer && disc.jacobian;

  // Closest points: data that vary along Γ, data that differ by region, outputs that show them.
  std::string why;
  bool data_vary = false;
  if (plan.system && disc.formulation != Formulation::csr_sph) {  // CSR-SPH evaluates g at x itself
    for (const SceneBoundary& b : problem.boundary) {
      if (varies_along_boundary(b.g) || varies_along_boundary(b.dg_du) || varies_along_boundary(b.u_inf)) {
        data_vary = true;
        why = "boundary data of region '" + b.region + "' vary along the boundary";
        break;
      }
    }
  }
  plan.regions = plan.system && problem.boundary.size() > 1;
  if (data_vary) {
    plan.closest_points = true;
  } else if (plan.regions) {
    plan.closest_points = true;
    why = "boundary data differ by region: each node needs its closest triangle's region";
  } else if (wants(scene, "closest") || wants(scene, "region")) {
    plan.closest_points = true;
    why = "output.fields asks for them";
  } else if (plan.curvature) {
    plan.closest_points = true;
    why = "the Jacobian correction reads curvature at the closest point";
  } else if (mesh != nullptr && plan.system && !mesh->defect_triangles.empty()) {
    plan.closest_points = true;
    why = "the mesh has defects: closest triangles tell which points they touch";
  }
  if (!plan.closest_points) {
    why = plan.system ? "boundary data are the same everywhere on the boundary: normals from the distance field suffice"
                      : "no output needs them";
  }

  // The band: as far from Γ as anything reads s exactly (nonlocal's band_reach, or a
  // geometry-only scene's kernel layer for its `layer` field), plus two voxels.
  BandReach reach;
  if (plan.system) {
    reach = band_reach(problem_spec(scene));
  } else {
    ProblemSpec layer_only;
    layer_only.layer = LayerChoice::kernel;
    layer_only.layer_kernel = disc.layer_kernel;
    layer_only.epsilon = disc.epsilon;
    layer_only.sigma = disc.sigma;
    layer_only.horizon = disc.horizon;
    reach = band_reach(layer_only);
  }
  plan.band_reach = reach.depth;
  plan.band_reason = reach.reason;
  plan.band_half_width = plan.band_reach + 2.0 * disc.spacing;

  std::string fields;
  for (const std::string& f : scene.output.fields) fields += (fields.empty() ? "" : ", ") + f;
  const std::string no_system =
      !plan.problem ? "no [problem]: a geometry-only scene" : "output.fields (" + fields + ") needs no solution, layer or kappa";
  const std::string no_solution = !plan.problem ? no_system : "output.fields (" + fields + ") shows no solution or error";
  auto add = [&](Stage stage, bool run, std::string reason) { plan.stages.push_back({stage, to_string(stage), run, std::move(reason)}); };
  const bool defects_known = mesh != nullptr;
  add(Stage::mesh_load, plan.mesh, plan.mesh ? "geometry.mesh" : "analytic shape '" + scene.geometry.shape + "'");
  add(Stage::mesh_check, plan.mesh,
      plan.mesh ? "defects decide the sign method and are reported" : "analytic shape: exact by construction");
  add(Stage::region_rules, !scene.geometry.regions.empty(),
      scene.geometry.regions.empty() ? "no [[geometry.region]] rules" : std::to_string(scene.geometry.regions.size()) + " rules");
  add(Stage::signed_distance, plan.mesh,
      plan.mesh ? "narrow band of half width " + std::to_string(plan.band_half_width) + " (" + plan.band_reason + " + 2h)"
                : "analytic shape: exact s, n, p at each query");
  add(Stage::smooth_surface, plan.mesh && scene.geometry.surface != SurfaceChoice::flat,
      !plan.mesh ? "analytic shape: exact by construction"
      : scene.geometry.surface == SurfaceChoice::flat
          ? "geometry.surface = \"flat\": the polyhedron itself"
          : "geometry.surface = \"" + to_string(scene.geometry.surface) + "\": the mesh read as a smooth part");
  add(Stage::closest_points, plan.mesh && plan.closest_points, plan.mesh ? why : "analytic shape: part of each query");
  add(Stage::curvature, plan.mesh && plan.curvature,
      plan.curvature ? (plan.mesh ? "Jacobian correction on" : "analytic shape: exact curvatures")
                     : (kernel_layer ? "discretization.jacobian is off" : "only the kernel layer's Jacobian correction reads curvature"));
  add(Stage::feature_size, plan.mesh && plan.system,
      !plan.system ? no_system
      : plan.mesh  ? "checks delta and epsilon against the thinnest wall"
                   : "analytic shape: the inradius is checked");
  (void)defects_known;
  add(Stage::points, plan.system, plan.system ? "grid points of the domain" : no_system);
  add(Stage::op, plan.system, plan.system ? "matrix-free nonlocal operator" : no_system);
  add(Stage::boundary_layer, plan.system, plan.system ? "formulation " + to_string(disc.formulation) : no_system);
  add(Stage::nonlocal_average, plan.nonlocal_average,
      plan.nonlocal_average ? "vc-nonlocal"
      : !plan.system        ? no_system
                            : "only vc-nonlocal averages the data");
  add(Stage::steady_solve, plan.solve && !plan.transient,
      !plan.solve      ? no_solution
      : plan.transient ? "time.mode = transient"
                       : "time.mode = steady");
  add(Stage::time_stepping, plan.transient,
      !plan.solve      ? no_solution
      : plan.transient ? "scheme " + to_string(scene.stepping.scheme)
                       : "steady scene");
  add(Stage::time_series, plan.time_series,
      plan.time_series ? "frames of the transient run (.pvd)"
      : !plan.solve    ? no_solution
                       : "steady scene: no time series allocated");
  add(Stage::diagnostics, plan.solve, plan.solve ? "mass, flux per region, balance" : no_solution);
  add(Stage::errors, plan.errors, plan.errors ? "problem.exact given" : !plan.solve && plan.problem ? no_solution : "no problem.exact");
  add(Stage::output, true, "fields " + fields);
  return plan;
}

}  // namespace nlgeo::app
