// Analytic shapes with exact signed distance, normals, closest points and principal curvatures,
// and tessellations of some of them. They are the oracles every mesh-based distance backend, the
// boundary layer and the curvature (Jacobian) correction are tested against.
//
// Conventions (docs/design.md section 2): s(x) is the signed distance to Γ, negative inside Ω;
// n(x) = ∇s(x) is the outward unit normal; p(x) = x − s(x) n(x) is the closest point on Γ.
// Principal curvatures are positive where Γ is convex (a ball of radius R has κ1 = κ2 = +1/R)
// and are returned sorted, κ1 >= κ2.
//
// Lower-dimensional shapes live in the leading coordinates (1D: x; 2D: x, y); their distance
// ignores the unused coordinates of a query point, and the closest point keeps them unchanged.
#pragma once

#include <array>
#include <memory>
#include <string>

#include <nlgeo/geometry/surface_query.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>
#include <nlgeo/geometry/vec3.hpp>

namespace nlgeo {

/// A shape Ω with boundary Γ whose signed distance, normal, closest point and curvatures are
/// known in closed form.
///
/// `query` is exact to rounding everywhere, including outside edges and corners. On the medial
/// axis (the centre of a ball, the axis of a torus, points equidistant from two box faces) the
/// closest point is not unique; there `query` returns one of the closest points, a unit normal
/// pointing from it to x (or the surface normal there when x is on the core of a tube or a ball
/// centre), and never NaN. The choice is deterministic: the same x always gives the same answer.
/// Query points must be finite; `query` and `principal_curvatures` throw ParameterError otherwise.
/// Immutable after construction and safe to query from many threads.
class AnalyticShape : public DistanceField {
 public:
  /// Spatial dimension of the shape: 1 (interval), 2 (disc) or 3.
  virtual int dimension() const = 0;

  /// Principal curvatures {κ1, κ2}, κ1 >= κ2, of Γ at the closest point p(x), in 1/world units,
  /// positive where Γ is convex.
  ///
  /// In 2D the single curvature of the boundary curve is κ1 and κ2 = 0; in 1D both are 0.
  /// Where p(x) lies on an edge of a non-smooth surface (box edges, cylinder rims) the curvature
  /// across the edge is a Dirac measure and is reported as 0; the other value is the normal
  /// curvature of the edge curve in the direction n(x) (0 for the straight box edges,
  /// (n · e_ρ) / r for a cylinder rim of radius r, with e_ρ its outward radial direction), which
  /// is continuous with the values of the two faces that meet there. Box corners report {0, 0}.
  /// With these values the area element of the parallel surface at distance t along n is
  /// Π_k (1 + t κ_k) wherever the closest point is unique.
  /// @param x query point, world space (finite).
  /// @throws ParameterError if x is not finite.
  virtual std::array<double, 2> principal_curvatures(const Vec3& x) const = 0;

  /// |Γ|: surface area in 3D, perimeter in 2D, number of end points (2) in 1D.
  virtual double boundary_measure() const = 0;

  /// |Ω|: volume in 3D, area in 2D, length in 1D (world units to the power dimension()).
  virtual double volume() const = 0;

  /// Tight axis-aligned bounding box of Ω, world space. Unused axes of 1D and 2D shapes have
  /// min = max = 0.
  virtual BoundingBox bounds() const = 0;

  /// Short lower-case name of the kind of shape ("interval", "disc", "ball", "box", "cylinder",
  /// "torus"), as used by the scene file's `shape` key.
  virtual std::string name() const = 0;

  /// True when Ω is convex (interval, disc, ball, box, cylinder, and those rotated): every segment
  /// between two points of Ω stays in Ω, so no pair of points is ever out of each other's sight.
  virtual bool convex() const { return false; }
};

/// The interval Ω = (a, b) of the x axis (1D). s(x) = max(a − x0, x0 − b) uses x0 only.
/// At the midpoint the normal is +e_x (closest point b).
/// @param a left end, world units. @param b right end, world units, b > a.
/// @throws ParameterError if a or b is not finite or b <= a.
std::unique_ptr<AnalyticShape> make_interval(double a, double b);

/// The disc |(x, y) − (cx, cy)| < radius in the z = 0 plane (2D); z of query points is ignored.
/// At the centre the normal is +e_x.
/// @param center centre, world space; center[2] must be 0.
/// @param radius radius, world units, > 0.
/// @throws ParameterError if a value is not finite, radius <= 0 or center[2] != 0.
std::unique_ptr<AnalyticShape> make_disc(Vec3 center, double radius);

/// The ball |x − center| < radius. At the centre the normal is +e_x.
/// @param center centre, world space. @param radius radius, world units, > 0.
/// @throws ParameterError if a value is not finite or radius <= 0.
std::unique_ptr<AnalyticShape> make_ball(Vec3 center, double radius);

/// The axis-aligned box (min, max) with exact signed distance, including the rounded level sets
/// outside edges and corners. Inside, on a tie between faces the face of the lowest axis wins, and
/// between the two faces of one axis the max face wins.
/// @param min lower corner, world space. @param max upper corner, world space, max > min per axis.
/// @throws ParameterError if a value is not finite or max[k] <= min[k] for some axis k.
std::unique_ptr<AnalyticShape> make_box(Vec3 min, Vec3 max);

/// The closed (capped) solid cylinder of the given radius around the segment
/// center ± half_length · axis/|axis|, with exact signed distance including outside the rims.
/// On the axis the radial direction is a fixed unit vector perpendicular to the axis.
/// @param center centre of the axis segment, world space.
/// @param axis axis direction, any non-zero length (normalised internally).
/// @param radius radius, world units, > 0. @param half_length half the height, world units, > 0.
/// @throws ParameterError if a value is not finite, axis is zero, radius <= 0 or half_length <= 0.
std::unique_ptr<AnalyticShape> make_cylinder(Vec3 center, Vec3 axis, double radius, double half_length);

/// The solid ring torus: points within minor_radius of the circle of radius major_radius
/// around `center` in the plane normal to `axis`. s(x) = |x − q(x)| − r with q(x) the nearest
/// point of that core circle. Principal curvatures at the closest point: 1/r around the tube and
/// cos θ / (R + r cos θ) along it, θ the angle on the tube from the outer equator (convex on the
/// outer equator, a saddle on the inner one). On the axis the radial direction is a fixed unit
/// vector perpendicular to the axis; on the core circle the normal is the outward radial one.
/// @param center centre, world space. @param axis symmetry axis, any non-zero length.
/// @param major_radius R, radius of the core circle, world units.
/// @param minor_radius r, tube radius, world units, 0 < r < R.
/// @throws ParameterError if a value is not finite, axis is zero, r <= 0 or r >= R (a horn or
///         spindle torus, whose distance is not |x − q| − r).
std::unique_ptr<AnalyticShape> make_torus(Vec3 center, Vec3 axis, double major_radius, double minor_radius);

/// `shape` turned by `degrees` about the line through `center` along `axis` (right-handed). Faces,
/// curvatures, area and volume are the shape's; bounds() is the box around its turned bounding box
/// (tight for a box).
/// @throws ParameterError if shape is not 3D, a value is not finite or axis is zero.
std::unique_ptr<AnalyticShape> make_rotated(std::unique_ptr<AnalyticShape> shape, Vec3 axis, double degrees, Vec3 center);

/// Icosphere: the icosahedron with each face split `subdivisions` times into 4, every vertex
/// projected onto the sphere (to rounding). Closed, outward-oriented, 20 · 4^subdivisions
/// triangles, one region "surface". The longest edge is about 1.32 · radius / 2^subdivisions.
/// @param center centre, world space. @param radius radius, world units, > 0.
/// @param subdivisions refinement level, 0 <= subdivisions <= 10.
/// @throws ParameterError if a value is not finite, radius <= 0 or subdivisions is out of range.
TriangleMesh tessellate_ball(Vec3 center, double radius, int subdivisions);

/// Torus surface sampled on the regular (φ, θ) grid, φ = 2π i / n_major around the axis,
/// θ = 2π j / n_minor around the tube from the outer equator; each grid quad is split into two
/// triangles. Vertices lie on the torus (to rounding); closed, outward-oriented,
/// 2 · n_major · n_minor triangles, one region "surface".
/// @param center, axis, R, r as for make_torus.
/// @param n_major vertices around the axis, >= 3. @param n_minor vertices around the tube, >= 3.
/// @throws ParameterError on invalid torus parameters, n_major < 3 or n_minor < 3.
TriangleMesh tessellate_torus(Vec3 center, Vec3 axis, double R, double r, int n_major, int n_minor);

/// The box surface as 12 triangles (two per face), 8 vertices, closed, outward-oriented,
/// one region "surface".
/// @param min lower corner, world space. @param max upper corner, world space, max > min per axis.
/// @throws ParameterError as make_box.
TriangleMesh tessellate_box(Vec3 min, Vec3 max);

/// An ellipsoid centred at `center` with the given semi-axes along x, y, z: a cube's six faces cut
/// into n × n squares (two triangles each, equal-angle spacing) and pushed onto the surface, so
/// that no vertex is a pole. Closed, welded, outward-oriented, 12 n² triangles, one region.
/// @throws ParameterError for n < 1 or a semi-axis that is not positive.
TriangleMesh tessellate_ellipsoid(const Vec3& center, const Vec3& semi_axes, int n);

/// A capped cylinder about the z axis: n segments around, rings along the side about as far apart
/// as the segments, each cap a fan around its centre. Closed, outward-oriented, one region.
/// @throws ParameterError for n < 3 or a radius or half length that is not positive.
TriangleMesh tessellate_cylinder(const Vec3& center, double radius, double half_length, int n);

}  // namespace nlgeo
