// The faces of a CAD mesh: patches of triangles between creases, so that the consistent layer can
// split a row's lost flux by face near a mesh's sharp edges (docs/design.md section 6, "Edges and
// corners") as it does for the analytic box and cylinder.
#pragma once

#include <functional>
#include <vector>

#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/smooth_surface.hpp>
#include <nlgeo/geometry/surface_query.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>

namespace nlgeo {

/// Labels the triangles of `mesh` by patch: two triangles sharing an edge (used by exactly two
/// triangles) are in one patch when their normals differ by less than `crease_degrees`. Zero-area
/// triangles get −1. Returns the number of patches.
int crease_patches(const TriangleMesh& mesh, double crease_degrees, std::vector<int>& patch_of_triangle);

/// `base` (the field the system reads: s, n, p and region) with the mesh's crease patches as its
/// faces. A face sample is the closest point on the patch, the unit normal there (the facet's, or
/// `surface_normal(triangle, p)`), the distance, s signed by the side of the facet, and the
/// facet's region. With a `smooth` surface the sample is its patch's instead: the closest point on
/// the curved patch, its normal, and s signed by that normal. A mesh whose creases leave one patch
/// (a smooth organic part) reports no faces.
/// The mesh, the exact backend, `base` and `smooth` must outlive it; thread-safe.
class MeshFaces final : public DistanceField {
 public:
  /// Labels the crease patches of `mesh` (crease_patches) and keeps references to the inputs.
  /// @param mesh            the mesh, the one `exact` was built on.
  /// @param exact           exact distance backend of that mesh.
  /// @param base            the field query() forwards to (s, n, p, region).
  /// @param crease_degrees  angle between neighbouring facets' normals, degrees, above which their edge is a crease.
  /// @param surface_normal  n(triangle, p) at a point p of triangle, or empty: the facet normal.
  /// @param smooth          curved patches to sample instead of the flat facets, or null.
  MeshFaces(const TriangleMesh& mesh, const ExactDistance& exact, const DistanceField& base, double crease_degrees,
            std::function<Vec3(int triangle, const Vec3& p)> surface_normal = {}, const SmoothSurface* smooth = nullptr);

  SurfacePoint query(const Vec3& x) const override { return base_.query(x); }
  int face_count() const override { return patches_ > 1 ? patches_ : 0; }
  FaceSample face_query(int face, const Vec3& x) const override;
  void faces_near(const Vec3& x, double reach, std::vector<std::pair<int, FaceSample>>& out) const override;
  bool face_extensions() const override { return false; }

  /// Patch of each triangle (−1 for zero-area ones).
  const std::vector<int>& patch_of_triangle() const { return patch_; }

 private:
  FaceSample sample(int triangle, const Vec3& x) const;

  const TriangleMesh& mesh_;
  const ExactDistance& exact_;
  const DistanceField& base_;
  std::function<Vec3(int, const Vec3&)> surface_normal_;
  const SmoothSurface* smooth_;
  std::vector<int> patch_;
  std::vector<std::vector<int>> triangles_of_patch_;
  int patches_ = 0;
};

}  // namespace nlgeo
