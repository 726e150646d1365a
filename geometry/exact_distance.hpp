// The `exact` signed-distance backend: CGAL AABB-tree closest points with a robust sign.
#pragma once

#include <memory>
#include <vector>

#include <nlgeo/geometry/surface_query.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>
#include <nlgeo/geometry/winding_number.hpp>

namespace nlgeo {

/// Options of the exact backend.
struct ExactDistanceOptions {
  /// Accuracy knobs of the hierarchical winding number that gives the sign.
  WindingNumberOptions winding{};
};

/// Exact unsigned distance, closest point and closest triangle from a CGAL AABB tree. The sign:
/// for a closed, consistently oriented mesh the exact pseudo-normal test (inside_closed);
/// otherwise the generalised winding number w(x) (inside ⇔ w > 1/2).
///
/// Why the winding number: it is defined for any triangle soup, equals the indicator of Ω
/// exactly for a closed oriented mesh, and degrades gracefully (w ≈ 1/2 only near holes) for
/// open or badly stitched meshes, where pseudo-normal and ray-parity signs flip whole regions.
/// Only the sign comes from it; the magnitude |s| is the exact point–triangle distance.
///
/// Build once, query from many threads.
class ExactDistance final : public DistanceField {
 public:
  /// Builds the AABB tree and the winding-number hierarchy.
  /// @throw InputError for an empty mesh or out-of-range indices.
  explicit ExactDistance(const TriangleMesh& mesh, const ExactDistanceOptions& options = {});
  ~ExactDistance() override;
  ExactDistance(const ExactDistance&) = delete;
  ExactDistance& operator=(const ExactDistance&) = delete;

  /// s, n, p and the closest triangle at world point x. The normal is (x − p)/|x − p| oriented by
  /// the sign, or the closest triangle's normal when x lies on the surface.
  SurfacePoint query(const Vec3& x) const override;
  /// Unsigned distance only (no sign evaluation); `closest` and `triangle` may be null.
  double unsigned_distance(const Vec3& x, Vec3* closest, int* triangle) const;
  /// Closest point and triangle, with a hint that speeds up the tree descent for coherent
  /// queries such as neighbouring voxels: `hint` must be a point ON mesh triangle
  /// `hint_triangle` (e.g. the previous query's answer), or the result names the wrong triangle.
  double unsigned_distance_with_hint(const Vec3& x, const Vec3& hint, int hint_triangle, Vec3* closest, int* triangle) const;
  /// Appends to `out` every mesh triangle whose bounding box meets the cube of half side `radius`
  /// around x (a superset of the triangles within `radius`; zero-area ones are never listed).
  void triangles_near(const Vec3& x, double radius, std::vector<int>& out) const;
  /// Robust inside test (generalised winding number > 1/2).
  bool inside(const Vec3& x) const;
  /// The generalised winding number w(x) itself (1 inside and 0 outside a closed mesh).
  double winding_number(const Vec3& x) const;
  /// Exact inside test for a closed, consistently oriented mesh, given x's closest triangle t:
  /// the sign of (x − p)·N with p the closest point on t and N the angle-weighted pseudo-normal
  /// of the feature (face, edge or vertex) that holds p (Bærentzen & Aanæs 2005). O(1).
  /// Meaningless for open or inconsistently oriented meshes: use inside() there.
  bool inside_closed(const Vec3& x, int triangle) const;
  /// The mesh the backend was built from.
  const TriangleMesh& mesh() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace nlgeo
