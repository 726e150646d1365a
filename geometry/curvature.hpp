// Discrete mean and Gaussian curvature of a triangle mesh, and the boundary-layer Jacobian built
// from them.
//
// The boundary layer integrates over the shell {p + s n(p) : p on Γ, |s| < δ}. Its volume element
// is |J(p, s)| dA(p) ds with |J| = Π_k (1 + s κ_k(p)) = 1 + 2 H(p) s + K(p) s², κ_k the principal
// curvatures (positive where Γ is convex), H = (κ1 + κ2)/2 the mean and K = κ1 κ2 the Gaussian
// curvature. This stage estimates H and K per vertex (Meyer, Desbrun, Schröder, Barr, "Discrete
// Differential-Geometry Operators for Triangulated 2-Manifolds", VisMath 2002/2003), interpolates
// them at a closest point p on triangle t, and evaluates |J|.
#pragma once

#include <vector>

#include <nlgeo/geometry/triangle_mesh.hpp>
#include <nlgeo/geometry/vec3.hpp>

namespace nlgeo {

/// Per-vertex curvature estimates; entry i belongs to mesh.vertices[i].
///
/// Sign convention: the mesh is outward oriented (counter-clockwise seen from outside), so a ball
/// of radius R has mean = 1/R and gaussian = 1/R². Flipping the orientation flips `mean` only.
struct VertexCurvature {
  /// Mean curvature H_i = (κ1 + κ2)/2, world units⁻¹. 0 at boundary and non-manifold vertices.
  std::vector<double> mean;
  /// Gaussian curvature K_i = κ1 κ2, world units⁻². 0 at boundary and non-manifold vertices.
  std::vector<double> gaussian;
  /// Mixed Voronoi area A_i of vertex i (Meyer et al. §3.4: Voronoi cell in non-obtuse
  /// triangles, ½ or ¼ of an obtuse triangle's area), world units². The A_i of all
  /// vertices partition the surface exactly (Σ_i A_i = surface_area), so Σ_i K_i A_i over a closed
  /// manifold mesh is its total angle defect, 2π χ (discrete Gauss–Bonnet). Reported for every
  /// vertex, including boundary and non-manifold ones; 0 for vertices used by no triangle.
  std::vector<double> mixed_area;
};

/// Estimates mean and Gaussian curvature at every vertex (Meyer et al. 2003).
///
/// - Mean curvature: H_i = ½ |K(x_i)| · sign, with the cotangent Laplacian
///   K(x_i) = (1 / 2A_i) Σ_j (cot α_ij + cot β_ij)(x_i − x_j) (Meyer et al. §3) and the sign
///   positive when K(x_i) points along the angle-weighted vertex normal (convex = positive).
/// - Gaussian curvature: K_i = (2π − Σ_j θ_j) / A_i, the angle defect over the mixed area
///   (Meyer et al. §4).
///
/// Vertices where the estimators do not apply get mean = gaussian = 0:
/// - boundary vertices (an incident edge used by exactly one triangle: open meshes, holes);
/// - non-manifold vertices (an incident edge used by three or more triangles, or a vertex whose
///   triangle fan is not one connected disk, e.g. two surfaces touching at a point);
/// - vertices used by no triangle, or whose mixed area is zero (all incident triangles degenerate).
///
/// Degenerate triangles never produce NaN or inf:
/// - a triangle with a repeated vertex index (i, i, j) has no surface and is ignored entirely;
/// - a zero-area triangle (twice its area ≤ 1e-12 × its longest edge squared) contributes no
///   cotangent weight and no area, but when all three of its edges have positive length its
///   corner angles (exactly 0, 0 and π for collinear corners) still enter the angle sums. This
///   keeps a vertex lying on the long edge of a sliver flat (defect 0) rather than reporting a
///   spurious defect of π, and keeps Gauss–Bonnet exact on closed meshes with slivers. The mean
///   curvature at its corners stays finite but is inaccurate, since its edges lose a weight;
/// - a triangle with a zero-length edge (two distinct vertices at the same position) contributes
///   nothing geometric; its vertices' angle sums then miss its corners.
///
/// Accuracy: on meshes whose 1-rings are near-regular the estimates converge to the smooth values
/// at O(h²) in the edge length h (measured on icospheres and regular torus grids, see
/// tests/test_curvature.cpp); on irregular meshes neither estimator is guaranteed to converge
/// pointwise (their integrals over patches do). Cost O(V + F log F).
///
/// @param mesh  triangle mesh, world space, consistently outward oriented (an inconsistent
///              orientation corrupts the sign of `mean`); should be vertex-welded
///              (weld_identical_vertices) or every triangle looks like an island with boundary.
/// @return one value per vertex in each array (sizes = mesh.vertices.size()).
/// @throw InputError if a triangle index is outside [0, vertices.size()) or a vertex referenced by
///        a triangle has a non-finite coordinate.
VertexCurvature vertex_curvatures(const TriangleMesh& mesh);

/// Mean and Gaussian curvature at one surface point.
struct CurvatureAt {
  /// Mean curvature H, world units⁻¹ (positive where convex).
  double mean = 0.0;
  /// Gaussian curvature K, world units⁻².
  double gaussian = 0.0;
};

/// Interpolates the vertex curvatures at a point of triangle t (linear, barycentric).
///
/// `point` is first replaced by the closest point of triangle t (so a point off the plane is
/// projected, and a point outside the triangle is clamped to its edges), which keeps the
/// barycentric weights in [0, 1] and the result between the vertex values. For a zero-area
/// triangle the three vertex values are averaged with equal weights.
///
/// @param mesh       the mesh `curvature` was computed from.
/// @param curvature  vertex_curvatures(mesh).
/// @param triangle   triangle index in [0, mesh.triangles.size()), e.g. SurfacePoint::triangle.
/// @param point      world-space point on, or near, triangle t (e.g. SurfacePoint::closest).
/// @return H and K at the point.
/// @throw ParameterError if `triangle` is out of range, `curvature` does not match the vertex
///        count of `mesh`, or `point` is not finite.
CurvatureAt curvature_at(const TriangleMesh& mesh, const VertexCurvature& curvature, int triangle, const Vec3& point);

/// Smallest value layer_jacobian returns (dimensionless).
inline constexpr double kMinLayerJacobian = 1e-3;

/// Boundary-layer volume factor |J| = 1 + 2 H s + K s² = (1 + s κ1)(1 + s κ2).
///
/// `s` is the SIGNED distance from the surface, negative inside Ω, so with the inward distance
/// r = −s this is 1 − 2 H r + K r²; a ball of radius R gives (1 − r/R)² inside and (1 + s/R)²
/// outside. |J| → 0 on the focal surface (r → 1/κ_max, the centre of the ball); there the
/// shell parametrisation stops being one-to-one, so callers should keep |s| below the reach of
/// the surface. Rather than return a value ≤ 0 (or a vanishing one that would blow up a division
/// by |J|), the result is clamped from below to kMinLayerJacobian = 1e-3. NaN inputs give NaN.
///
/// @param mean      mean curvature H at the closest point, world units⁻¹.
/// @param gaussian  Gaussian curvature K at the closest point, world units⁻².
/// @param s         signed distance of the point from the surface, world units (negative inside).
/// @return max(1 + 2 H s + K s², kMinLayerJacobian), dimensionless.
double layer_jacobian(double mean, double gaussian, double s);

}  // namespace nlgeo
