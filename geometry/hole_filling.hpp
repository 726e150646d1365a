// Holes of an open mesh: found, measured and filled, so that the domain's boundary is a real
// surface.
//
// The winding number closes a hole "by the obvious cap" (its level set ½), but the distance the
// solve reads is to the triangles, not to that cap: across a hole s does not vanish where the
// domain ends, and a refinement study diverges there. Filling the hole makes the boundary the
// mesh's own. Each hole is filled as CGAL's Polygon Mesh Processing does it (Liepa, "Filling
// holes in meshes", SGP 2003): a minimal-area triangulation of its boundary loop, refined to the
// density of the faces around it, and faired (a bi-Laplacian patch with C¹ continuity to its
// neighbourhood), on a small halfedge mesh of the faces within a few rings of the hole.
//
// A hole is a loop of boundary edges (each used by one face), walked against the winding of its
// faces. What a user wants filled depends on the hole: a scan's missing patches, small against
// the part, yes; the open mouth of a bowl, no. `HoleFilling::small` fills those whose span (the
// diagonal of their loop's bounding box) is at most `small_span` of their component's bounding
// box diagonal; `all` fills every one.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlgeo/geometry/triangle_mesh.hpp>

namespace nlgeo {

/// Which holes fill_holes fills.
enum class HoleFilling { none, small, all };

/// "none", "small", "all" (inline: the scene reader needs it without the CGAL behind the filling).
inline std::string to_string(HoleFilling which) {
  return which == HoleFilling::small ? "small" : which == HoleFilling::all ? "all" : "none";
}

/// A loop of boundary edges: the vertices in order, walked against the winding of the faces on
/// it (the way a patch closing it traverses them).
struct BoundaryLoop {
  /// Mesh vertex indices along the loop, in walking order (the first is not repeated at the end).
  std::vector<int> vertices;
  /// The face on each edge (vertices[k], vertices[k + 1]).
  std::vector<int> faces;
  /// The walk came back to its first vertex (false for a chain that ends where loops touch).
  bool closed = false;
};

/// Every loop of boundary edges (edges used by exactly one face), in order of their first edge.
/// Where loops touch at a vertex, each outgoing edge starts a walk of its own.
std::vector<BoundaryLoop> boundary_loops(const TriangleMesh& mesh);

/// What the loop spans: its centroid, its plane (the normal of its vector area, Newell's
/// method), its vector area's length and the diagonal of its bounding box.
struct LoopGeometry {
  Vec3 centroid{0.0, 0.0, 0.0};  ///< Mean of the loop's vertex positions, world space.
  Vec3 normal{0.0, 0.0, 0.0};    ///< Unit normal of the vector area (zero when that area vanishes).
  double flat_area = 0.0;        ///< Length of the vector area, world units² (the area of a planar loop).
  double span = 0.0;             ///< Diagonal of the loop vertices' bounding box, world units.
};
/// Measures `loop` on the vertices of `mesh` (an empty loop gives all zeros).
LoopGeometry loop_geometry(const TriangleMesh& mesh, const BoundaryLoop& loop);

/// One hole, as the report gives it.
struct HoleReport {
  /// Boundary edges on the hole's loop (as many as its vertices).
  std::int64_t boundary_edges = 0;
  /// Mean of the loop's vertex positions, world space (where the report places the hole).
  Vec3 centroid{0.0, 0.0, 0.0};
  /// Its span: the diagonal of its loop's bounding box, world units.
  double span = 0.0;
  /// Bounding-box diagonal of the edge-connected part the hole lies in, world units.
  double part_diagonal = 0.0;
  /// Whether a patch was added to the mesh for it.
  bool filled = false;
  /// Why not, when not filled ("larger than a fifth of its part", "its neighbourhood is not
  /// manifold", ...).
  std::string reason;
  /// The patch's area, world units² (0 when not filled).
  double area = 0.0;
  /// Faces the patch added.
  std::int64_t faces = 0;
  /// Vertices the patch added (refinement's new interior vertices; 0 for a bare triangulation).
  std::int64_t vertices = 0;
  /// Largest distance of the patch's vertices from the hole's plane, world units (how far fairing bulged it).
  double plane_distance = 0.0;
  /// Whether fairing succeeded (true, too, for a three-edge hole closed by its own triangle).
  bool faired = false;
  /// How the patch was made: "triangulated, refined and faired", "the triangle of its three
  /// corners", "triangulated over its boundary (it touches another hole at a vertex)", ...
  std::string method;
};

/// Options of fill_holes.
struct HoleFillingOptions {
  /// Which holes to fill: none, those small against their part (see small_span), or all.
  HoleFilling which = HoleFilling::small;
  /// `small`: fill a hole whose span is at most this fraction of its part's bounding-box diagonal.
  double small_span = 0.2;
  /// Rings of faces around a hole that its patch is faired against (C¹ needs at least 2).
  int rings = 3;
};

/// The mesh with its holes filled, and a report per hole (every loop, filled or not).
struct FilledHoles {
  /// The input mesh with the patches appended (its own vertices and faces keep their indices).
  TriangleMesh mesh;
  /// One report per boundary loop of the input, in boundary_loops order.
  std::vector<HoleReport> holes;
  /// Number of holes that were filled.
  std::int64_t filled() const;
};

/// Fills the holes `options.which` selects (see the file comment). The mesh must be consistently
/// oriented (the patch takes the winding of the faces around it). Each patch takes the region
/// of the faces on its loop (the most frequent one). Deterministic.
/// @throw nothing on a hole it cannot fill: that hole's report says why, and the mesh keeps it.
FilledHoles fill_holes(const TriangleMesh& mesh, const HoleFillingOptions& options);

/// Every hole of `mesh` with its size and place, none filled (what `nlgeo check` reports).
std::vector<HoleReport> find_holes(const TriangleMesh& mesh);

/// One line for a run's warnings: "filled 12 of 12 holes (119 boundary edges, area 0.23 in 340
/// faces, at most 0.004 from their planes); ...".
std::string describe(const FilledHoles& filled);

/// One line per hole for a report: "hole of 9 edges at (x, y, z): filled, 0.0123 of area in 14
/// faces, 0.002 from its plane" or "... not filled: larger than ...".
std::string describe(const HoleReport& hole);

}  // namespace nlgeo
