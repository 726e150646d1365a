#include "apps/sdf_job.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "apps/json_report.hpp"
#include "geometry/curvature.hpp"
#include "geometry/errors.hpp"
#include "geometry/exact_distance.hpp"
#include "geometry/vdb_band.hpp"

namespace nlgeo::app {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

bool wants(const SdfSettings& s, const std::string& field) {
  return std::find(s.fields.begin(), s.fields.end(), field) != s.fields.end();
}

}  // namespace

const std::vector<std::string>& sdf_field_names() {
  static const std::vector<std::string> names{"sdf", "normal", "closest", "layer", "phase", "region", "curvature"};
  return names;
}

SdfResult run_sdf(const TriangleMesh& mesh, SdfSettings settings) {
  for (const std::string& f : settings.fields)
    if (std::find(sdf_field_names().begin(), sdf_field_names().end(), f) == sdf_field_names().end())
      throw ParameterError("unknown field '" + f + "'; choose from sdf, normal, closest, layer, phase, region, curvature");
  if (!(settings.voxel > 0.0) || !std::isfinite(settings.voxel)) {
    std::ostringstream msg;
    msg << "voxel size must be a positive number, got " << settings.voxel << "; pass e.g. --voxel 0.01 (world units)";
    throw ParameterError(msg.str());
  }
  if (settings.layer.epsilon <= 0.0) settings.layer.epsilon = 3.0 * settings.voxel;
  if (settings.horizon < 0.0 || !std::isfinite(settings.horizon))
    throw ParameterError("horizon delta must be a non-negative number, got " + std::to_string(settings.horizon));
  // The band is as wide as the widest thing that reads the distance: the layer or the horizon.
  const double needed = std::max(settings.layer.epsilon * layer_support(settings.layer), settings.horizon);
  if (settings.band <= 0.0) {
    settings.band = needed + 2.0 * settings.voxel;
  } else if (settings.band < needed) {
    std::ostringstream msg;
    msg << "band half-width " << settings.band << " is narrower than what reads the distance (max of epsilon x layer support and "
        << "horizon = " << needed << "); use --band " << needed + 2.0 * settings.voxel << " or more";
    throw ParameterError(msg.str());
  }
  // Region ids and the curvature Jacobian need closest triangles: only the exact backend has them.
  const bool exact = settings.backend == DistanceBackend::exact;
  const bool need_closest = wants(settings, "normal") || wants(settings, "closest") || wants(settings, "region") ||
                            wants(settings, "curvature") || (settings.curvature && exact);
  if (!exact && wants(settings, "region"))
    throw ParameterError("the region field needs closest triangles, which only --backend exact provides");

  SdfResult result;
  nlohmann::json stages = nlohmann::json::array();
  auto t0 = Clock::now();
  MeshCheckOptions check_options;
  check_options.self_intersections = settings.self_intersections;
  result.mesh_report = check_mesh(mesh, check_options);
  stages.push_back({{"stage", "mesh-check"}, {"status", "run"}, {"seconds", seconds_since(t0)}});
  if (!result.mesh_report.usable_for_signed_distance)
    throw InputError("the mesh is not usable for a signed distance: " + result.mesh_report.unusable_reason);

  t0 = Clock::now();
  DistanceBandOptions band_options{.voxel = settings.voxel, .half_width = settings.band, .backend = settings.backend,
                                   .sign = settings.sign, .closest_points = need_closest};
  result.band = build_distance_band(mesh, band_options);
  const double band_seconds = seconds_since(t0);
  stages.push_back({{"stage", "signed-distance"}, {"status", "run"}, {"seconds", band_seconds},
                    {"substages", to_json(result.band.stages)}, {"active_voxels", result.band.active.size()}});
  const DistanceBand& band = result.band;
  const std::size_t n = band.active.size();

  // Curvature at the closest points, for the Jacobian |J| = 1 + 2Hs + Ks².
  std::vector<double> mean_curvature, jacobian;
  const bool curvature = exact && (settings.curvature || wants(settings, "curvature"));
  t0 = Clock::now();
  if (curvature) {
    const VertexCurvature vc = vertex_curvatures(mesh);
    mean_curvature.resize(n);
    jacobian.resize(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
      for (std::size_t a = range.begin(); a != range.end(); ++a) {
        const CurvatureAt c = curvature_at(mesh, vc, band.triangle[a], band.closest[a]);
        mean_curvature[a] = c.mean;
        jacobian[a] = layer_jacobian(c.mean, c.gaussian, band.s[a]);
      }
    });
  }
  stages.push_back({{"stage", "curvature"}, {"status", curvature ? "run" : "skipped"}, {"seconds", curvature ? seconds_since(t0) : 0.0}});

  t0 = Clock::now();
  const bool layer_or_phase = wants(settings, "layer") || wants(settings, "phase");
  auto add_scalar = [&](const std::string& name, auto&& value, bool single = false) {
    GridField f{.name = name, .components = 1, .values = std::vector<double>(n), .single_precision = single};
    for (std::size_t a = 0; a < n; ++a) f.values[a] = value(a);
    result.fields.push_back(std::move(f));
  };
  auto add_vector = [&](const std::string& name, const std::vector<Vec3>& v) {
    GridField f{.name = name, .components = 3, .values = std::vector<double>(3 * n), .single_precision = false};
    for (std::size_t a = 0; a < n; ++a)
      for (std::size_t k = 0; k < 3; ++k) f.values[3 * a + k] = v[a][k];
    result.fields.push_back(std::move(f));
  };
  if (wants(settings, "sdf")) add_scalar("sdf", [&](std::size_t a) { return band.s[a]; });
  if (wants(settings, "normal")) add_vector("normal", band.normal);
  if (wants(settings, "closest")) add_vector("closest_point", band.closest);
  if (wants(settings, "layer")) add_scalar("layer", [&](std::size_t a) { return boundary_layer(settings.layer, band.s[a]); });
  if (wants(settings, "phase"))
    add_scalar("phase", [&](std::size_t a) { return phase_field(settings.phase, settings.layer.epsilon, band.s[a]); });
  if (wants(settings, "region")) add_scalar("region", [&](std::size_t a) { return static_cast<double>(band.region[a]); });
  if (wants(settings, "curvature")) add_scalar("mean_curvature", [&](std::size_t a) { return mean_curvature[a]; });
  stages.push_back({{"stage", "boundary-layer+phase-field"}, {"status", layer_or_phase ? "run" : "skipped"}, {"seconds", seconds_since(t0)}});

  result.area = area_identity(band.s, band.active.grid.cell_volume(), settings.layer, result.mesh_report.area, jacobian);

  nlohmann::json& r = result.report;
  r["mesh"] = to_json(result.mesh_report);
  r["parameters"] = {{"voxel", settings.voxel},
                     {"band_half_width", settings.band},
                     {"band_half_width_voxels", settings.band / settings.voxel},
                     {"horizon", settings.horizon},
                     {"openvdb_half_width_voxels", band.vdb_half_width_voxels},
                     {"backend", exact ? "exact" : "vdb"},
                     {"sign", band.sign_method},
                     {"layer_kernel", to_string(settings.layer.kernel)},
                     {"epsilon", settings.layer.epsilon},
                     {"layer_support", layer_support(settings.layer)},
                     {"phase_field", to_string(settings.phase)},
                     {"fields", settings.fields}};
  const UniformGrid& g = band.active.grid;
  r["grid"] = {{"origin", {g.origin[0], g.origin[1], g.origin[2]}},
               {"spacing", g.spacing},
               {"dims", {g.dims[0], g.dims[1], g.dims[2]}},
               {"nodes_in_box", g.node_count()},
               {"active_nodes", n},
               {"active_fraction", static_cast<double>(n) / static_cast<double>(g.node_count())}};
  r["area_identity"] = to_json(result.area);
  nlohmann::json quality = {{"sign_method", band.sign_method}};
  if (exact) {
    quality["openvdb_value_error_mean_voxels"] = band.vdb_error_mean_voxels;
    quality["openvdb_value_error_max_voxels"] = band.vdb_error_max_voxels;
    if (band.sign_method == "pseudo-normal") {
      quality["openvdb_sign_disagreements"] = band.vdb_sign_disagreements;
      quality["winding_arbitrated_nodes"] = band.winding_arbitrated_nodes;
    }
  }
  if (band.sign_method == "winding-number") {
    quality["ambiguous_sign_nodes"] = band.ambiguous_sign_nodes;
    quality["ambiguous_sign_fraction"] = n > 0 ? static_cast<double>(band.ambiguous_sign_nodes) / static_cast<double>(n) : 0.0;
  }
  r["field_quality"] = quality;
  r["stages"] = stages;
  r["sdf_stage_seconds"] = band_seconds;
  return result;
}

}  // namespace nlgeo::app
