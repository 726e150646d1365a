// The one interface every signed-distance backend answers: analytic shapes, the exact mesh
// backend (CGAL AABB tree + robust sign) and the OpenVDB narrow band.
#pragma once

#include <utility>
#include <vector>

#include <nlgeo/geometry/vec3.hpp>

namespace nlgeo {

/// What a backend knows about the surface Γ at a query point x (world space).
struct SurfacePoint {
  /// Signed distance s(x) to Γ, negative inside Ω (OpenVDB's convention), world units.
  double s = 0.0;
  /// Outward unit normal n(x) = ∇s(x); on Γ itself the surface normal.
  Vec3 normal{0.0, 0.0, 0.0};
  /// Closest point p(x) = x − s(x) n(x) on Γ, world space.
  Vec3 closest{0.0, 0.0, 0.0};
  /// Index of the closest mesh triangle, or −1 for analytic shapes.
  int triangle = -1;
  /// Boundary region of the closest point (index into the mesh's region names; 0 for shapes).
  int region = 0;
};

/// One smooth face of a piecewise-smooth Γ seen from a point x (docs/design.md section 6, "Edges
/// and corners"): the face's smooth extension (the whole plane of a box face, the infinite
/// cylinder of a cylinder's side) gives s, n and p, so they stay smooth across the edges where the
/// face ends; `distance` is the distance from x to the face itself.
struct FaceSample {
  /// Signed distance to the extension (negative on Ω's side), world units.
  double s = 0.0;
  /// Its gradient: the extension's outward unit normal at the foot point.
  Vec3 normal{0.0, 0.0, 0.0};
  /// The foot point on the extension, x − s n, world space.
  Vec3 closest{0.0, 0.0, 0.0};
  /// Distance from x to the bounded face (≥ |s|).
  double distance = 0.0;
  /// Boundary region of the face.
  int region = 0;
};

/// A signed distance function with normals and closest points.
///
/// Implementations are immutable after construction and safe to query from many threads.
class DistanceField {
 public:
  virtual ~DistanceField() = default;
  /// s, n, p (and the closest triangle) at world point x.
  virtual SurfacePoint query(const Vec3& x) const = 0;
  /// Number of smooth faces Γ is made of where the backend knows them (a box: 6; a capped
  /// cylinder: 3), 0 when Γ is one smooth surface or its pieces are unknown.
  virtual int face_count() const { return 0; }
  /// Face `face` (0 ≤ face < face_count()) seen from x. The default has no faces.
  virtual FaceSample face_query(int face, const Vec3& x) const;
  /// Appends the faces within `reach` of x (FaceSample::distance ≤ reach) with what x sees of
  /// them. The default asks face_query of every face.
  virtual void faces_near(const Vec3& x, double reach, std::vector<std::pair<int, FaceSample>>& out) const;
  /// True when face_query's s is a smooth extension of the face beyond its edges (analytic
  /// shapes); false when it is only the distance to the face itself (mesh patches), so that only
  /// the face's tangent plane at the foot point extends it.
  virtual bool face_extensions() const { return true; }
};

}  // namespace nlgeo
