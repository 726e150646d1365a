// A mesh made into what a problem or a distance field reads (docs/design.md section 3), stage by
// stage, owning everything it builds: the exact distance, the narrow band, the smooth surface the
// band is moved onto (or none: the polyhedron), the field a problem queries (the band, with
// interpolated normals where asked, and the crease patches of the layer), and curvature at any
// closest point. `nlgeo sdf` and `nlgeo solve` both run it; prepare_surface_domain() is all of it
// in one call.
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlgeo/geometry/band_field.hpp>
#include <nlgeo/geometry/curvature.hpp>
#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/mesh_faces.hpp>
#include <nlgeo/geometry/smooth_surface.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>

namespace nlgeo {

/// What a mesh stands for: the smooth surface through its vertices, the polyhedron itself, or
/// `automatic`: smooth for a closed, consistently oriented mesh with the exact backend and smooth
/// normals, the polyhedron otherwise.
enum class SurfaceChoice { automatic, smooth, flat };
/// Every SurfaceChoice, in the order their names are listed: the one list every reader accepts.
inline constexpr std::array kSurfaceChoices{SurfaceChoice::automatic, SurfaceChoice::smooth, SurfaceChoice::flat};

/// The name of `choice`: "auto", "smooth" or "flat" (what parse_surface_choice() reads).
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
/// The surface choice named "auto", "smooth" or "flat" (the spelling of to_string()).
/// @throw ParameterError for another name; the message lists the valid ones.
SurfaceChoice parse_surface_choice(const std::string& name);

/// The normals boundary data read on the polyhedron: corner normals interpolated across each
/// triangle with creases kept (`smooth`), or the facets' own (`face`; a smooth surface is then
/// refused).
enum class NormalChoice { smooth, face };
/// Every NormalChoice, in the order their names are listed.
inline constexpr std::array kNormalChoices{NormalChoice::smooth, NormalChoice::face};

/// The name of `choice`: "smooth" or "face" (what parse_normal_choice() reads).
inline std::string to_string(NormalChoice choice) { return choice == NormalChoice::smooth ? "smooth" : "face"; }
/// The normal choice named "smooth" or "face" (the spelling of to_string()).
/// @throw ParameterError for another name; the message lists the valid ones.
NormalChoice parse_normal_choice(const std::string& name);

/// Options of SurfaceDomain: the band to build and which surface and normals it stands for.
struct SurfaceDomainOptions {
  /// The band: voxel h, half width, backend, sign; closest points are added for a smooth surface.
  DistanceBandOptions band;
  /// Smooth surface through the vertices, the polyhedron (`flat`, the default), or decided by the mesh.
  SurfaceChoice surface = SurfaceChoice::flat;
  /// Normals read on the polyhedron: interpolated corner normals or the facets' (must be `smooth`
  /// for a smooth surface).
  NormalChoice normals = NormalChoice::smooth;
  /// Edges sharper than this (degrees) stay sharp: in the normals, the smooth surface, the patches.
  double crease_angle = 30.0;
  /// Build the exact distance even for the OpenVDB backend (off-band queries of a problem).
  bool exact_queries = false;
};

/// A mesh region rule: triangles whose centroid and unit normal satisfy `applies` get `region`.
struct TriangleRegionRule {
  /// Region to assign: an index into the mesh's region_names.
  int region = 0;
  /// Predicate on a triangle's centroid (world space) and unit normal (zero for a zero-area triangle).
  std::function<bool(const Vec3& centroid, const Vec3& normal)> applies;
};

/// Applies the rules in order to every triangle (a later rule wins) and returns the number of
/// triangles per region (size: region_names.size()). Zero-area triangles see a zero normal.
/// @throw ParameterError for a rule region outside [0, region_names.size()).
std::vector<std::int64_t> apply_region_rules(TriangleMesh& mesh, const std::vector<TriangleRegionRule>& rules);

/// Owns a mesh and everything built from it for a problem or a distance field (see the file
/// comment). The build_* stages run in the order declared; each accessor is valid after the stage
/// that fills it. Not copyable: the fields it hands out refer to its members.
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

  /// Whether the domain stands for the smooth surface (decided by the constructor), not the polyhedron.
  bool smooth() const { return smooth_; }
  /// The mesh the domain owns (as passed to the constructor).
  const TriangleMesh& mesh() const { return mesh_; }
  /// The options as used: band.closest_points is set when the surface is smooth.
  const SurfaceDomainOptions& options() const { return options_; }
  /// Null for the OpenVDB backend without exact_queries.
  const ExactDistance* exact() const { return exact_.get(); }
  /// The narrow band (empty before build_band or after release_band); on the smooth surface after
  /// build_smooth_surface.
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
  /// After build_field: the band as a field, without the crease patches. @throw ParameterError before it.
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
