#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/named_enum.hpp>
#include <nlgeo/geometry/smooth_normals.hpp>
#include <nlgeo/geometry/surface_domain.hpp>

namespace nlgeo {

SurfaceChoice parse_surface_choice(const std::string& name) { return parse_named_enum<SurfaceChoice>(name, kSurfaceChoices, "surface"); }

NormalChoice parse_normal_choice(const std::string& name) { return parse_named_enum<NormalChoice>(name, kNormalChoices, "normal kind"); }

std::vector<std::int64_t> apply_region_rules(TriangleMesh& mesh, const std::vector<TriangleRegionRule>& rules) {
  const auto regions = static_cast<int>(mesh.region_names.size());
  for (const TriangleRegionRule& rule : rules)
    if (rule.region < 0 || rule.region >= regions)
      throw ParameterError("a region rule names region " + std::to_string(rule.region) + " of " + std::to_string(regions) +
                           "; add its name to the mesh's region names first");
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Vec3 c = triangle_centroid(mesh, static_cast<int>(t));
    const Vec3 an = triangle_area_normal(mesh, static_cast<int>(t));
    const Vec3 nn = norm(an) > 0.0 ? (1.0 / norm(an)) * an : Vec3{0.0, 0.0, 0.0};
    for (const TriangleRegionRule& rule : rules)
      if (rule.applies(c, nn)) mesh.triangle_region[t] = rule.region;
  }
  std::vector<std::int64_t> count(mesh.region_names.size(), 0);
  for (int r : mesh.triangle_region) ++count[static_cast<std::size_t>(r)];
  return count;
}

SurfaceDomain::SurfaceDomain(TriangleMesh mesh, SurfaceDomainOptions options) : mesh_(std::move(mesh)), options_(std::move(options)) {
  const bool exact_backend = options_.band.backend == DistanceBackend::exact;
  if (options_.surface == SurfaceChoice::smooth && options_.normals != NormalChoice::smooth)
    throw ParameterError("a smooth surface has its own normals; use the polyhedron (surface flat) for the facets' normals");
  if (options_.surface == SurfaceChoice::smooth && !exact_backend)
    throw ParameterError("the OpenVDB backend has no closest triangles to move onto the smooth surface; use the exact backend");
  smooth_ = options_.surface == SurfaceChoice::smooth || (options_.surface == SurfaceChoice::automatic && exact_backend &&
                                                          options_.normals == NormalChoice::smooth && is_closed_and_oriented(mesh_));
  options_.band.closest_points = options_.band.closest_points || smooth_;
  if (exact_backend || options_.exact_queries) exact_ = std::make_unique<ExactDistance>(mesh_);
}

void SurfaceDomain::build_band(const ProgressFn& progress) { band_ = build_distance_band(mesh_, options_.band, exact_.get(), progress); }

void SurfaceDomain::build_smooth_surface() {
  if (!smooth_) return;
  surface_ = std::make_unique<SmoothSurface>(mesh_, *exact_, options_.crease_angle);
  project_band(*surface_, mesh_, band_);
}

void SurfaceDomain::build_field(bool faces) {
  // Boundary data read the normal at the closest point: on the polyhedron, interpolated corner
  // normals (creases above the crease angle stay sharp) instead of the facets' jumping ones.
  std::function<Vec3(int, const Vec3&)> normal;
  if (surface_) {  // s, n and p already on the smooth surface; off-lattice queries too
    band_field_ = std::make_unique<BandField>(band_, surface_.get());
  } else if (options_.band.closest_points && options_.normals == NormalChoice::smooth) {
    corner_normals_ = corner_normals(mesh_, options_.crease_angle);
    normal = [this](int t, const Vec3& p) { return interpolated_normal(mesh_, corner_normals_, t, p); };
    band_field_ = std::make_unique<BandField>(band_, exact_.get(), normal);
  } else {
    band_field_ = std::make_unique<BandField>(band_, exact_.get());
  }
  if (faces) {
    if (!exact_) throw ParameterError("the crease patches need the exact distance; build the domain with exact_queries");
    faces_ = std::make_unique<MeshFaces>(mesh_, *exact_, *band_field_, options_.crease_angle, std::move(normal), surface_.get());
  }
}

void SurfaceDomain::build_curvature() {
  if (!surface_) vertex_curvature_ = vertex_curvatures(mesh_);
  curvature_ready_ = true;
}

const DistanceField& SurfaceDomain::field() const {
  if (faces_) return *faces_;
  return band_field();
}

const BandField& SurfaceDomain::band_field() const {
  if (!band_field_) throw ParameterError("the surface domain has no field yet; call build_field first");
  return *band_field_;
}

CurvatureAt SurfaceDomain::curvature(int t, const Vec3& p) const {
  if (!curvature_ready_) throw ParameterError("the surface domain has no curvature yet; call build_curvature first");
  if (surface_) {  // the patch's own curvature at the closest point
    const auto [u, v] = surface_->coordinates(t, p);
    const SurfaceCurvature c = surface_->curvature(t, u, v);
    return {c.mean, c.gaussian};
  }
  return curvature_at(mesh_, vertex_curvature_, t, p);
}

std::unique_ptr<SurfaceDomain> prepare_surface_domain(TriangleMesh mesh, const SurfaceDomainOptions& options, bool faces, bool curvature,
                                                      const ProgressFn& progress) {
  auto domain = std::make_unique<SurfaceDomain>(std::move(mesh), options);
  domain->build_band(progress);
  domain->build_smooth_surface();
  domain->build_field(faces);
  if (curvature) domain->build_curvature();
  return domain;
}

}  // namespace nlgeo
