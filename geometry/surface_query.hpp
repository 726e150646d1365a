// The one interface every signed-distance backend answers: analytic shapes, the exact mesh
// backend (CGAL AABB tree + robust sign) and the OpenVDB narrow band.
#pragma once

#include "geometry/vec3.hpp"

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

/// A signed distance function with normals and closest points.
///
/// Implementations are immutable after construction and safe to query from many threads.
class DistanceField {
 public:
  virtual ~DistanceField() = default;
  /// s, n, p (and the closest triangle) at world point x.
  virtual SurfacePoint query(const Vec3& x) const = 0;
};

}  // namespace nlgeo
