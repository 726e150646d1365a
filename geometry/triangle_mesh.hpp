// The plain triangle-mesh value type every geometry stage works on.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlgeo/geometry/vec3.hpp>

namespace nlgeo {

/// An indexed triangle mesh with named boundary regions.
///
/// `vertices` are world-space positions (file units after the loader's scale/translate);
/// `triangles` index into `vertices` (counter-clockwise seen from outside = outward orientation);
/// `triangle_region[t]` indexes `region_names` and names the boundary region of triangle t
/// (mesh groups, STL solids, materials). Every mesh has at least one region.
struct TriangleMesh {
  /// Vertex positions, world space.
  std::vector<Vec3> vertices;
  /// Corner vertex indices (a, b, c) of each triangle, counter-clockwise seen from outside.
  std::vector<std::array<int, 3>> triangles;
  /// Region of each triangle, an index into region_names (readers treat an empty vector as region 0 throughout).
  std::vector<int> triangle_region;
  /// Name of each boundary region, indexed by region number.
  std::vector<std::string> region_names;
};

/// Axis-aligned bounding box, world space.
struct BoundingBox {
  Vec3 min{0.0, 0.0, 0.0};  ///< Corner with the smallest x, y and z.
  Vec3 max{0.0, 0.0, 0.0};  ///< Corner with the largest x, y and z.
  /// Largest edge length of the box.
  double max_extent() const;
  /// Length of the box diagonal.
  double diagonal() const;
};

/// Bounding box of the vertices actually referenced by triangles. Returns a zero box for an empty mesh.
BoundingBox bounding_box(const TriangleMesh& mesh);

/// Area of triangle t (world units squared).
double triangle_area(const TriangleMesh& mesh, int t);

/// Unnormalised normal (b - a) x (c - a) of triangle t; its length is twice the area.
Vec3 triangle_area_normal(const TriangleMesh& mesh, int t);

/// Centroid (a + b + c)/3 of triangle t, world space.
Vec3 triangle_centroid(const TriangleMesh& mesh, int t);

/// Total surface area, sum of triangle areas (world units squared).
double surface_area(const TriangleMesh& mesh);

/// Signed enclosed volume by the divergence theorem; positive for a closed outward-oriented mesh.
/// For an open mesh the value depends on the origin and is only indicative.
double signed_volume(const TriangleMesh& mesh);

/// Merges vertices with bit-identical coordinates (STL and split-normal exports store a copy per
/// corner) and returns the welded mesh. Triangle order and regions are unchanged.
TriangleMesh weld_identical_vertices(const TriangleMesh& mesh);

/// The key of the undirected edge {a, b}: the same for (a, b) and (b, a).
inline std::uint64_t edge_key(int a, int b) {
  const auto lo = static_cast<std::uint64_t>(std::min(a, b)), hi = static_cast<std::uint64_t>(std::max(a, b));
  return (lo << 32) | hi;
}

/// Edge (edge_key) → the triangles using it, in triangle order, for the triangles `keep` accepts
/// (all when empty). Two per edge on a closed manifold mesh; one on a boundary; more where it is
/// non-manifold.
std::unordered_map<std::uint64_t, std::vector<int>> edge_triangles(const TriangleMesh& mesh, const std::function<bool(int)>& keep = {});

/// Squared distance from x to triangle (a, b, c) and the closest point on it, by the exact
/// region test of Ericson, "Real-Time Collision Detection", 5.1.5. Used as a brute-force oracle.
/// `feature` (optional) receives which part of the triangle holds the closest point:
/// 0 = interior, 1/2/3 = corner a/b/c, 4/5/6 = edge ab/bc/ca.
double point_triangle_squared_distance(const Vec3& x, const Vec3& a, const Vec3& b, const Vec3& c, Vec3* closest, int* feature = nullptr);

}  // namespace nlgeo
