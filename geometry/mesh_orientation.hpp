// Orienting every component of a mesh consistently and outward, automatically.
//
// The sign of the distance (pseudo-normal or winding number) trusts the winding of the faces. CAD
// exports and scans often wind a few faces against their neighbours, or a whole shell inward; the
// winding number then cancels inside that shell and its body silently drops out of the domain.
// `outward_orientation` decides, from the mesh alone, which faces to reverse:
//   1. each orientable component is made consistent, keeping the winding of the larger share of
//      its area (so a shell with a dozen wrong faces loses those, not the rest);
//   2. each closed component faces outward, unless it lies inside another closed component (a
//      cavity of a hollow part), which makes it face inward: orientation by nesting depth, the
//      rule of the winding number. A component lies inside another when all its sampled vertices
//      have winding number above 1/2 with respect to that one; overlapping parts (some vertices
//      inside, some outside) are both outward, so their union is the domain;
//   3. open components (holes, scans) are reversed together when, together, they face inward
//      (their cone volume about the centre of the mesh is negative).
// Non-orientable components (a Moebius band) are left as they are: they have no outward.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlgeo/geometry/triangle_mesh.hpp>

namespace nlgeo {

/// Which triangles to reverse, and why. Counts describe the mesh as given.
struct OrientationFix {
  /// Triangles to reverse, ascending.
  std::vector<int> flipped;
  /// Triangles wound against the larger share of their component (winding conflicts).
  std::int64_t rewound_triangles = 0;
  /// Closed components reversed as a whole (an inward shell, or a cavity facing outward).
  std::int64_t reversed_closed_components = 0;
  /// Closed components inside another closed component: cavities, facing inward.
  std::int64_t cavities = 0;
  /// Open components reversed because together they faced inward.
  std::int64_t reversed_open_components = 0;
  /// Components with no consistent orientation, left as they are.
  std::int64_t non_orientable_components = 0;
  /// Whether applying the fix reverses any triangle.
  bool changes_anything() const { return !flipped.empty(); }
};

/// Decides the consistent, outward orientation of every component (see the file comment).
/// Deterministic; zero-area triangles are never flipped. O(n log n) plus one winding-number tree
/// per closed component that could contain another.
OrientationFix outward_orientation(const TriangleMesh& mesh);

struct OrientationResult;
/// The same, from the mesh's consistent_orientation (when the caller has it already).
OrientationFix outward_orientation(const TriangleMesh& mesh, const OrientationResult& parity);

/// Why the triangles are reversed, in words: "10 edges with inconsistent winding, 4 triangles
/// wound against their neighbours, 1 closed shell facing the wrong way, ...". `conflicts` is
/// the mesh check's count of edges wound inconsistently.
std::string describe(const OrientationFix& fix, std::int64_t conflicts);

/// The mesh with the triangles of `fix.flipped` reversed (corners 1 and 2 swapped).
TriangleMesh apply_orientation(const TriangleMesh& mesh, const OrientationFix& fix);

}  // namespace nlgeo
