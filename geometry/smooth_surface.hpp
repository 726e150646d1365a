// A smooth surface through a mesh's vertices (docs/design.md section 6, "A smooth surface from a
// mesh"): the mesh read as samples of a curved part, not as the polyhedron itself.
//
// Each triangle becomes a quadratic patch p(w) = Σ w_i p_i + Σ_edges w_i w_j d_ij over its
// barycentric coordinates w. The bump d_ij of an edge depends only on that edge's two vertices,
// so neighbouring patches meet without cracks:
// - a smooth edge takes half of Phong tessellation's bump, d = −½[((p_j − p_i)·n_i) n_i +
//   ((p_i − p_j)·n_j) n_j], with n the vertex normals of the edge's patch: a quadratic height
//   function fitted to the vertex's two rings of neighbours in the patch (second order on any
//   mesh); with exact normals the edge curve is within O(h⁴) of a circle;
// - a crease edge (dihedral angle above the crease angle, or an open or non-manifold edge) takes
//   the same construction with the crease curve's tangents t instead of the normals,
//   d = ½[(e·t_i) t_i − (e·t_j) t_j], so a circular rim stays circular and sharp; at a corner
//   (a vertex with other than two crease edges) that end contributes nothing;
// - a planar patch has zero bumps and straight creases stay straight: polyhedral CAD parts are
//   unchanged by the construction.
// Distance, closest point and normal come from the patches: the closest point is a Newton
// projection onto the patches near the polyhedron's own closest point. Curvature comes from the
// same quadric fits that give the vertex normals, interpolated across each patch.
#pragma once

#include <array>
#include <vector>

#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/surface_query.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>

namespace nlgeo {

struct DistanceBand;

/// Mean H = (κ1 + κ2)/2 (positive where Γ is convex) and Gaussian K = κ1 κ2 curvature.
struct SurfaceCurvature {
  double mean = 0.0;      ///< Mean curvature H, world units⁻¹ (positive where Γ is convex).
  double gaussian = 0.0;  ///< Gaussian curvature K, world units⁻².
};

/// The closest point of one patch to x: where it is (triangle t, coordinates u = w1, v = w2),
/// the squared distance and whether it lies inside the patch (0), on an edge (1) or at a corner (2).
struct PatchFoot {
  /// Triangle t whose patch holds the foot (−1: none found).
  int triangle = -1;
  /// Patch coordinate u = w1 of the foot, in [0, 1].
  double u = 0.0, v = 0.0;  ///< Patch coordinate v = w2 of the foot, in [0, 1] (u + v ≤ 1).
  /// |p(u, v) − x|², world units².
  double squared_distance = 0.0;
  /// Where on the patch the foot lies: 0 inside, 1 on an edge, 2 at a corner.
  int feature = 0;
};

/// The curved surface of a closed or open triangle mesh, as a DistanceField. Immutable after
/// construction and thread-safe; the mesh and the exact backend must outlive it.
class SmoothSurface final : public DistanceField {
 public:
  /// Builds the vertex normals, curvatures and edge bumps of every patch (straightening folded ones).
  /// @param mesh            the mesh to smooth; referenced, not copied.
  /// @param exact           exact distance backend of that mesh (the polyhedron's closest points); referenced.
  /// @param crease_degrees  dihedral angle above which an edge stays sharp, in (0, 180].
  /// @throw ParameterError for a crease angle out of range.
  SmoothSurface(const TriangleMesh& mesh, const ExactDistance& exact, double crease_degrees = 30.0);

  /// s, n, p, triangle and region at x: the polyhedron's answer moved onto the patches.
  SurfacePoint query(const Vec3& x) const override;
  /// The same from the polyhedron's closest triangle and point at x, and its sign (inside).
  SurfacePoint project(const Vec3& x, int flat_triangle, const Vec3& flat_closest, bool flat_inside) const;
  /// The point of patch t closest to x, starting from coordinates (u, v).
  PatchFoot closest_on_patch(int t, const Vec3& x, double u, double v) const;

  /// The point of the patch of triangle t at coordinates (u, v), world space.
  Vec3 point(int t, double u, double v) const;
  /// Outward unit normal of the patch of triangle t at (u, v) (the flat facet's where the patch's
  /// tangents are parallel).
  Vec3 normal(int t, double u, double v) const;
  /// Curvature of the patch of triangle t at (u, v): the vertex fits' interpolated linearly; zero at a
  /// corner whose fit had too few neighbours.
  SurfaceCurvature curvature(int t, double u, double v) const;
  /// Coordinates (u, v) of the point of flat triangle t nearest to p (clamped to the triangle).
  std::array<double, 2> coordinates(int t, const Vec3& p) const;

  /// Area of the surface and the volume it encloses (outward oriented, closed), by a 7-point rule
  /// on each patch: exact for the volume (its integrand is of degree 4), within 1e-6 relative for
  /// the area on meshes fine enough to need no straightening.
  double area() const;
  /// Volume enclosed by the patches, (1/3)∫ p·n dA, world units³ (see area(); negative for an inward
  /// mesh, origin-dependent for an open one).
  double volume() const;
  /// Largest distance of a patch from its flat triangle (a bound), world units.
  double max_deviation() const { return max_deviation_; }
  /// Edges kept sharp (creases, open and non-manifold edges).
  int crease_edges() const { return crease_edges_; }
  /// Triangles whose patch folded (a mesh too coarse for its bends) and were made flat.
  int straightened() const { return straightened_; }

 private:
  // The normal that decides the side of x at foot p: the patch's inside it, the sum of the two
  // patches' along an edge, the vertex normal at a corner.
  Vec3 pseudo_normal(const PatchFoot& foot, const Vec3& p) const;

  const TriangleMesh& mesh_;
  const ExactDistance& exact_;
  std::vector<std::array<int, 3>> neighbour_;                      // triangle across edge k, or −1
  std::vector<std::array<Vec3, 3>> corner_normal_;                 // the vertex normal at each corner (all patches)
  std::vector<std::array<SurfaceCurvature, 3>> corner_curvature_;  // the quadric fits' at the corners
  std::vector<std::array<Vec3, 3>> bump_;                          // per triangle, edge k from corner k to corner k + 1
  std::vector<double> deviation_;                                  // per triangle, bound on |p(w) − flat(w)|
  double max_deviation_ = 0.0;
  int crease_edges_ = 0;
  int straightened_ = 0;
};

/// Moves a band built on the flat mesh (with closest points and triangles) onto `surface`: s,
/// normal, closest point, triangle and region of every node. Deterministic; parallel.
void project_band(const SmoothSurface& surface, const TriangleMesh& mesh, DistanceBand& band);

}  // namespace nlgeo
