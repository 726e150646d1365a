// A mesh made into what a problem or a distance field reads (docs/design.md section 3), stage by
// stage, owning everything it builds: the exact distance, the narrow band, the smooth surface the
// band is moved onto (or none: the polyhedron), the field a problem queries (the band, with
// interpolated normals where asked, and the crease patches of the layer), and curvature at any
// closest point. `nlgeo sdf` and `nlgeo solve` both run it; prepare_surface_domain() is all of it
// in one call.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "geometry/band_field.hpp"
#include "geometry/curvature.hpp"
#include "geometry/distance_band.hpp"
#include "geometry/exact_distance.hpp"
#include "geometry/mesh_faces.hpp"
#include "geometry/smooth_surface.hpp"
#include "geometry/triangle_mesh.hpp"

namespace nlgeo {

/// What a mesh stands for: the smooth surface through its vertices, the polyhedron itself, or
/// `automatic`: smooth for a closed, consistently oriented mesh with the exact backend and smooth
/// normals, the polyhedron otherwise.
enum class SurfaceChoice { automatic, smooth, flat };

/// "auto" | "smooth" | "flat", and back. @throw ParameterError for another name.
inline std::string to_string(SurfaceChoice choice) {
  switch (choice) {
    case SurfaceChoice::automatic:
      return "auto";
    case SurfaceChoice::smooth:
      return "smooth";
    case SurfaceChoice::flat:
      return "flat";
  }
  return "?";
}
SurfaceChoice parse_surface_choice(const std::string& name);

/// The normals boundary data read on the polyhedron: corner normals interpolated across each
/// triangle with creases kept (`smooth`), or the facets' own (`face`; a smooth surface is then
/// refused).
enum class NormalChoice { smooth, face };

/// "smooth" | "face", and back. @throw ParameterError for another name.
inline std::string to_string(NormalChoice choice) { return choice == NormalChoice::smooth ? "smooth" : "face"; }
NormalChoice parse_normal_choice(const std::string& name);

struct SurfaceDomainOptions {
  /// The band: voxel h, half width, backend, sign; closest points are added for a smooth surface.
  DistanceBandOptions band;
  SurfaceChoice surface = SurfaceChoice::flat;
  NormalChoice normals = NormalChoice::smooth;
  /// Edges sharper than this (degrees) stay sharp: in the normals, the smooth surface, the patches.
  double crease_angle = 30.0;
  /// Build the exact distance even for the OpenVDB backend (off-band queries of a problem).
  bool exact_queries = false;
};

/// A mesh region rule: triangles whose centroid and unit normal satisfy `applies` get `region`.
struct TriangleRegionRule {
  int region = 0;
  std::function<bool(const Vec3& centroid, const Vec3& normal)> applies;
};

/// Applies the rules in order to every triangle (a later rule wins) and returns the number of
/// triangles per region (size: region_names.size()). Zero-area triangles see a zero normal.
/// @throw ParameterError for a rule region outside [0, region_names.size()).
std::vector<std::int64_t> apply_region_rules(TriangleMesh& mesh, const std::vector<TriangleRegionRule>& rules);

class SurfaceDomain {
 public:
  /// Takes the (prepared) mesh; decides smooth or flat (the closedness test runs here, once) and
  /// builds the exact distance when the backend is exact or `exact_queries` is set.
  /// @throw ParameterError for a smooth surface with facet normals or the OpenVDB backend.
  SurfaceDomain(TriangleMesh mesh, SurfaceDomainOptions options);
  SurfaceDomain(const SurfaceDomain&) = delete;
  SurfaceDomain& operator=(const SurfaceDomain&) = delete;

  /// The narrow band (distance_band.hpp); `progress` gets the exact distances' fraction.
  void build_band(const ProgressFn& progress = {});
  /// The smooth surface, and the band moved onto it; nothing for the polyhedron.
  void build_smooth_surface();
  /// The field a problem queries: the band (s, n, p from the smooth surface, or the polyhedron
  /// with the normals asked for), and with `faces` the crease patches of the layer's face split.
  void build_field(bool faces);
  /// Vertex curvatures where the polyhedron is the surface (the smooth surface has its own).
  void build_curvature();

  bool smooth() const { return smooth_; }
  const TriangleMesh& mesh() const { return mesh_; }
  const SurfaceDomainOptions& options() const { return options_; }
  /// Null for the OpenVDB backend without exact_queries.
  const ExactDistance* exact() const { return exact_.get(); }
  const DistanceBand& band() const { return band_; }
  /// Moves the band out (for a caller that keeps only it); the domain's field and band are then
  /// empty.
  DistanceBand release_band() {
    band_field_.reset();
    faces_.reset();
    return std::move(band_);
  }
  /// Null for the polyhedron.
  const SmoothSurface* smooth_surface() const { return surface_.get(); }
  /// After build_field: what a problem queries (the patches, else the band field).
  const DistanceField& field() const;
  const BandField& band_field() const;
  /// Mean and Gaussian curvature at point p of triangle t: the smooth surface's own, else the
  /// interpolated vertex estimates (after build_curvature). @throw ParameterError before it.
  CurvatureAt curvature(int t, const Vec3& p) const;

 private:
  TriangleMesh mesh_;
  SurfaceDomainOptions options_;
  bool smooth_ = false;
  std::unique_ptr<ExactDistance> exact_;
  DistanceBand band_;
  std::unique_ptr<SmoothSurface> surface_;
  std::vector<std::array<Vec3, 3>> corner_normals_;
  std::unique_ptr<BandField> band_field_;
  std::unique_ptr<MeshFaces> faces_;
  VertexCurvature vertex_curvature_;
  bool curvature_ready_ = false;
};

/// All the stages in one call: band, smooth surface, field (with the patches when `faces`) and
/// curvature when `curvature`.
std::unique_ptr<SurfaceDomain> prepare_surface_domain(TriangleMesh mesh, const SurfaceDomainOptions& options, bool faces = false,
                                                      bool curvature = false, const ProgressFn& progress = {});

}  // namespace nlgeo
