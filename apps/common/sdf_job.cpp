#include "apps/common/sdf_job.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <sstream>

#include <nlgeo/geometry/band_field.hpp>
#include <nlgeo/geometry/curvature.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/smooth_surface.hpp>
#include <nlgeo/geometry/surface_domain.hpp>
#include <nlgeo/nonlocal/problem.hpp>

#include "apps/common/domain_checks.hpp"
#include "apps/common/geometry_warnings.hpp"
#include "apps/common/json_report.hpp"

namespace nlgeo::app {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

bool wants(const SdfSettings& s, const std::string& field) { return std::find(s.fields.begin(), s.fields.end(), field) != s.fields.end(); }

/// What reads the distance farthest from Γ: the kernel layer's support or the horizon, as a
/// vc-local problem with that layer would (nonlocal's band_reach).
double reach(const SdfSettings& s) {
  ProblemSpec spec;
  spec.layer = LayerChoice::kernel;
  spec.layer_kernel = s.layer.kernel;
  spec.epsilon = s.layer.epsilon;
  spec.sigma = s.layer.sigma;
  spec.horizon = s.horizon;
  return band_reach(spec).depth;
}

/// Fills the defaults and refuses what cannot work, before any work is done.
void resolve(SdfSettings& s) {
  if (s.fields.empty()) s.fields = default_sdf_fields(s.backend);
  for (const std::string& f : s.fields)
    if (std::find(sdf_field_names().begin(), sdf_field_names().end(), f) == sdf_field_names().end())
      throw ParameterError("--fields: unknown field '" + f + "'; choose from sdf, normal, closest, layer, phase, region, curvature");
  if (!(s.voxel > 0.0) || !std::isfinite(s.voxel)) {
    std::ostringstream msg;
    msg << "voxel size must be a positive number, got " << s.voxel << "; pass e.g. --voxel 0.01 (world units)";
    throw ParameterError(msg.str());
  }
  if (s.layer.epsilon <= 0.0) s.layer.epsilon = 3.0 * s.voxel;
  if (!std::isfinite(s.layer.epsilon))
    throw ParameterError("--epsilon must be a finite positive number, got " + std::to_string(s.layer.epsilon));
  if (s.horizon < 0.0 || !std::isfinite(s.horizon))
    throw ParameterError("horizon delta must be a non-negative number, got " + std::to_string(s.horizon));
  const double needed = reach(s);
  if (s.band <= 0.0) {
    s.band = needed + 2.0 * s.voxel;
  } else if (s.band < needed || !std::isfinite(s.band)) {
    std::ostringstream msg;
    msg << "band half-width " << s.band << " is narrower than what reads the distance (max of epsilon x layer support and "
        << "horizon = " << needed << "); use --band " << needed + 2.0 * s.voxel << " or more";
    throw ParameterError(msg.str());
  }
  if (s.surface == SurfaceChoice::smooth && s.backend != DistanceBackend::exact)
    throw ParameterError("--surface smooth moves the exact closest points onto the smooth surface; use --backend exact or --surface flat");
  if (!(s.crease_angle > 0.0 && s.crease_angle <= 180.0))
    throw ParameterError("--crease-angle must be in (0, 180] degrees, got " + std::to_string(s.crease_angle));
  // Region ids and curvature need each node's closest triangle: only the exact backend has it.
  if (s.backend != DistanceBackend::exact)
    for (const char* f : {"region", "curvature"})
      if (wants(s, f))
        throw ParameterError(std::string("the ") + f +
                             " field needs each node's closest triangle, which only --backend exact provides; "
                             "drop it from --fields or use --backend exact");
}

/// Mean curvature and the Jacobian |J| = 1 + 2Hs + Ks² at each band node's closest point: the
/// smooth surface's where the band was moved onto it, else the mesh's vertex curvatures.
void curvature_at_nodes(const SurfaceDomain& domain, std::vector<double>& mean, std::vector<double>& jacobian) {
  const DistanceBand& band = domain.band();
  const std::size_t n = band.active.size();
  mean.resize(n);
  jacobian.resize(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
    for (std::size_t a = range.begin(); a != range.end(); ++a) {
      const CurvatureAt c = domain.curvature(band.triangle[a], band.closest[a]);
      mean[a] = c.mean;
      jacobian[a] = layer_jacobian(c.mean, c.gaussian, band.s[a]);
    }
  });
}

/// The requested per-node fields, in a fixed order.
std::vector<GridField> node_fields(const SdfSettings& s, const DistanceBand& band, const std::vector<double>& mean_curvature) {
  const std::size_t n = band.active.size();
  std::vector<GridField> fields;
  auto scalar = [&](const std::string& name, auto&& value) {
    GridField f{.name = name, .components = 1, .values = std::vector<double>(n), .single_precision = false};
    for (std::size_t a = 0; a < n; ++a) f.values[a] = value(a);
    fields.push_back(std::move(f));
  };
  auto vector = [&](const std::string& name, const std::vector<Vec3>& v) {
    GridField f{.name = name, .components = 3, .values = std::vector<double>(3 * n), .single_precision = false};
    for (std::size_t a = 0; a < n; ++a)
      for (std::size_t k = 0; k < 3; ++k) f.values[3 * a + k] = v[a][k];
    fields.push_back(std::move(f));
  };
  if (wants(s, "sdf")) scalar("sdf", [&](std::size_t a) { return band.s[a]; });
  if (wants(s, "normal")) vector("normal", band.normal);
  if (wants(s, "closest")) vector("closest_point", band.closest);
  if (wants(s, "layer")) scalar("layer", [&](std::size_t a) { return boundary_layer(s.layer, band.s[a]); });
  if (wants(s, "phase")) scalar("phase", [&](std::size_t a) { return phase_field(s.phase, s.layer.epsilon, band.s[a]); });
  if (wants(s, "region")) scalar("region", [&](std::size_t a) { return static_cast<double>(band.region[a]); });
  if (wants(s, "curvature")) scalar("mean_curvature", [&](std::size_t a) { return mean_curvature[a]; });
  return fields;
}

/// The warnings `solve` gives too: the mesh's defects and what preparation changed, walls thinner
/// than the layer or horizon, and a layer that misses the surface area.
std::vector<std::string> geometry_warnings(const SdfSettings& s, const SdfResult& r) {
  std::vector<std::string> w = r.prepared.check.warnings;
  w.insert(w.end(), r.prepared.changes.begin(), r.prepared.changes.end());
  const double width = reach(s);
  const ThinFeature thin = thinnest_feature(r.band, width);
  const PartSize part{.volume = 0.0, .area = surface_area(r.prepared.mesh), .memory = static_cast<double>(available_memory_bytes())};
  if (auto t = thin_wall_warning(thin, width, s.voxel,
                                 "the boundary layer of each face is cut short by the opposite face there, so the layer misses area",
                                 {.widths = "--epsilon (and --horizon)",
                                  .spacing = "--voxel",
                                  .ratio = {},
                                  .measured = "the report's area_identity (the layer's miss of the mesh's area)"},
                                 part))
    w.push_back(*t);
  const AreaIdentity& a = r.area;
  const double sum = a.corrected ? a.layer_sum_corrected : a.layer_sum;
  const std::string hint = a.corrected
                               ? "The sum is curvature-corrected: the rest is the layer's resolution; use a smaller --epsilon and --voxel"
                               : "Part of a plain sum's miss is the curvature term (about -2 H epsilon): --backend exact adds the "
                                 "curvature-corrected sum; a smaller --epsilon shrinks both";
  if (auto l = layer_area_warning(sum, a.exact_area, hint)) w.push_back(*l);
  return w;
}

nlohmann::json parameters_json(const SdfSettings& s, const DistanceBand& band) {
  return {{"voxel", s.voxel},
          {"band_half_width", s.band},
          {"band_half_width_voxels", s.band / s.voxel},
          {"horizon", s.horizon},
          {"openvdb_half_width_voxels", band.vdb_half_width_voxels},
          {"backend", to_string(s.backend)},
          {"sign", band.sign_method},
          {"layer_kernel", to_string(s.layer.kernel)},
          {"epsilon", s.layer.epsilon},
          {"layer_support", layer_support(s.layer)},
          {"phase_field", to_string(s.phase)},
          {"fields", s.fields}};
}

nlohmann::json quality_json(const DistanceBand& band, bool exact) {
  const auto n = static_cast<double>(band.active.size());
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
    quality["ambiguous_sign_fraction"] = n > 0 ? static_cast<double>(band.ambiguous_sign_nodes) / n : 0.0;
  }
  return quality;
}

}  // namespace

const std::vector<std::string>& sdf_field_names() {
  static const std::vector<std::string> names{"sdf", "normal", "closest", "layer", "phase", "region", "curvature"};
  return names;
}

std::vector<std::string> default_sdf_fields(DistanceBackend backend) {
  if (backend == DistanceBackend::exact) return {"sdf", "normal", "layer", "phase", "region"};
  return {"sdf", "normal", "layer", "phase"};
}

SdfResult run_sdf(TriangleMesh mesh, SdfSettings settings) {
  resolve(settings);
  const auto poll = [&](const char* where) { report_progress(settings.progress, where); };
  const bool exact = settings.backend == DistanceBackend::exact;
  SdfResult result;
  nlohmann::json stages = nlohmann::json::array();

  auto t0 = Clock::now();
  result.prepared = prepare_mesh(std::move(mesh), settings.name, settings.preparation);
  const TriangleMesh& prepared = result.prepared.mesh;
  stages.push_back(
      {{"stage", "mesh-check"}, {"status", "run"}, {"seconds", seconds_since(t0)}, {"preparation", to_json(result.prepared.log)}});

  poll("the signed distance");
  t0 = Clock::now();
  const bool need_closest = wants(settings, "normal") || wants(settings, "closest") || wants(settings, "region") ||
                            wants(settings, "curvature") || (settings.curvature && exact);
  const SurfaceDomainOptions options{.band = {.voxel = settings.voxel,
                                              .half_width = settings.band,
                                              .backend = settings.backend,
                                              .sign = settings.sign,
                                              .closest_points = need_closest},
                                     .surface = settings.surface,
                                     .crease_angle = settings.crease_angle};
  // At least 40 bytes per band node (its distance, normal and index): refused before allocating.
  const double band_nodes = surface_area(prepared) * 2.0 * settings.band / std::pow(settings.voxel, 3);
  refuse_beyond_memory(40.0 * band_nodes, short_number(band_nodes) + " band nodes at voxel " + short_number(settings.voxel), "--voxel");
  SurfaceDomain domain(prepared, options);  // a copy of the mesh: the result keeps the prepared one
  domain.build_band(settings.progress);
  const double band_seconds = seconds_since(t0);
  stages.push_back({{"stage", "signed-distance"},
                    {"status", "run"},
                    {"seconds", band_seconds},
                    {"substages", to_json(domain.band().stages)},
                    {"active_voxels", domain.band().active.size()}});

  poll("the smooth surface");
  t0 = Clock::now();
  domain.build_smooth_surface();
  const SmoothSurface* surface = domain.smooth_surface();
  nlohmann::json surface_stage = {
      {"stage", "smooth-surface"}, {"status", surface ? "run" : "skipped"}, {"seconds", surface ? seconds_since(t0) : 0.0}};
  if (surface)
    surface_stage.update({{"crease_edges", surface->crease_edges()},
                          {"straightened_triangles", surface->straightened()},
                          {"max_deviation", surface->max_deviation()},
                          {"area", surface->area()},
                          {"enclosed_volume", surface->volume()}});
  stages.push_back(surface_stage);

  std::vector<double> mean_curvature, jacobian;
  const bool curvature = exact && (settings.curvature || wants(settings, "curvature"));
  poll("the curvature");
  t0 = Clock::now();
  if (curvature) {
    domain.build_curvature();
    curvature_at_nodes(domain, mean_curvature, jacobian);
  }
  stages.push_back({{"stage", "curvature"}, {"status", curvature ? "run" : "skipped"}, {"seconds", curvature ? seconds_since(t0) : 0.0}});
  result.band = domain.release_band();

  t0 = Clock::now();
  result.fields = node_fields(settings, result.band, mean_curvature);
  const bool layer_or_phase = wants(settings, "layer") || wants(settings, "phase");
  stages.push_back(
      {{"stage", "boundary-layer+phase-field"}, {"status", layer_or_phase ? "run" : "skipped"}, {"seconds", seconds_since(t0)}});

  result.area = area_identity(result.band.s, result.band.active.grid.cell_volume(), settings.layer,
                              surface ? surface->area() : surface_area(prepared), jacobian);
  result.warnings = geometry_warnings(settings, result);

  nlohmann::json& r = result.report;
  r["mesh"] = to_json(result.prepared.check);
  r["preparation"] = to_json(result.prepared.log);
  r["parameters"] = parameters_json(settings, result.band);
  const UniformGrid& g = result.band.active.grid;
  const std::size_t n = result.band.active.size();
  r["grid"] = {{"origin", {g.origin[0], g.origin[1], g.origin[2]}},
               {"spacing", g.spacing},
               {"dims", {g.dims[0], g.dims[1], g.dims[2]}},
               {"nodes_in_box", g.node_count()},
               {"active_nodes", n},
               {"active_fraction", static_cast<double>(n) / static_cast<double>(g.node_count())}};
  r["area_identity"] = to_json(result.area);
  r["field_quality"] = quality_json(result.band, exact);
  r["warnings"] = result.warnings;
  r["stages"] = stages;
  r["sdf_stage_seconds"] = band_seconds;
  return result;
}

}  // namespace nlgeo::app
