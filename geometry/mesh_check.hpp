// Mesh diagnostics (what `nlgeo check` reports) and optional repairs.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlgeo/geometry/hole_filling.hpp>
#include <nlgeo/geometry/mesh_orientation.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>

namespace nlgeo {

/// One boundary region and how many triangles carry it.
struct RegionCount {
  std::string name;            ///< The region's name (TriangleMesh::region_names).
  std::int64_t triangles = 0;  ///< Triangles whose region it is.
};

/// Everything `nlgeo check` says about a mesh. Edge counts are over the welded mesh.
struct MeshReport {
  /// Vertices of the mesh as checked (including any no triangle uses).
  std::int64_t vertices = 0;
  /// Triangles of the mesh as checked, degenerate ones included.
  std::int64_t triangles = 0;
  /// Bounding box of the vertices the triangles use, world space.
  BoundingBox bounds;
  /// Total area, world units squared (degenerate faces contribute 0).
  double area = 0.0;
  /// Signed volume by the divergence theorem; meaningful only when closed.
  double signed_volume = 0.0;
  /// Edges used by exactly one triangle (holes).
  std::int64_t boundary_edges = 0;
  /// Edges used by three or more triangles.
  std::int64_t non_manifold_edges = 0;
  /// Manifold edges whose two triangles traverse them in the same direction (winding conflicts).
  std::int64_t orientation_conflicts = 0;
  /// Edge-connected components.
  std::int64_t components = 0;
  /// Components that admit no consistent orientation (a Möbius band): such a surface has no inside.
  std::int64_t non_orientable_components = 0;
  /// Triangles of zero area (coincident or collinear corners).
  std::int64_t degenerate_faces = 0;
  /// Pairs of non-adjacent triangles that intersect (CGAL PMP::self_intersections), capped at
  /// `self_intersection_cap`; `self_intersections_capped` says when the cap was hit.
  std::int64_t self_intersections = 0;
  /// The count stopped at the cap: there are at least `self_intersections` pairs, maybe more.
  bool self_intersections_capped = false;
  /// The triangles of the counted self-intersecting pairs, sorted.
  std::vector<int> self_intersecting_triangles;
  /// Centroids of the first degenerate (zero-area) faces, at most 16.
  std::vector<Vec3> degenerate_where;
  /// Every hole (loop of boundary edges) with its size and place; none filled.
  std::vector<HoleReport> holes;
  /// No boundary and no non-manifold edges.
  bool closed = false;
  /// No winding conflicts and every component orientable.
  bool consistently_oriented = false;
  /// Closed, consistently oriented and with positive signed volume.
  bool outward = false;
  /// Triangle count of every region, in region_names order (regions with no triangles included).
  std::vector<RegionCount> regions;
  /// The orientation `sdf` and `solve` give the mesh before anything else (outward_orientation):
  /// the triangles they reverse and why. Empty when the mesh is consistent and outward already.
  OrientationFix orientation;
  /// What `orientation` would reverse, and why, as a warning ("inconsistent orientation (...)");
  /// empty when nothing. Kept apart from `warnings`: a run that orients the mesh says what it did
  /// instead (PreparedMesh::changes), while `nlgeo check` lists it with the warnings.
  std::string orientation_warning;
  /// True when a signed distance can be defined: the surface, oriented as above, encloses a volume
  /// (the one rule: its generalised winding number exceeds 1/2 somewhere off the surface, probed on
  /// a lattice of its bounding box and just behind a sample of its faces). Open,
  /// self-intersecting and inconsistently wound meshes are usable; a flat sheet, faces that cancel
  /// in pairs and a non-orientable surface are not.
  bool usable_for_signed_distance = false;
  /// Why the mesh is not usable, or empty.
  std::string unusable_reason;
  /// Triangles with a defect, sorted: on a boundary or non-manifold edge or a winding conflict,
  /// of zero area, or in a counted self-intersecting pair. Lets a solve say how much of the
  /// domain's boundary layer the defects touch.
  std::vector<int> defect_triangles;
  /// Human-readable notes (defects that do not block a signed distance).
  std::vector<std::string> warnings;
};

/// Options of check_mesh.
struct MeshCheckOptions {
  /// Stop counting self-intersecting pairs after this many (the test is O(n log n) but a soup can
  /// have O(n²) pairs).
  std::int64_t self_intersection_cap = 100000;
  /// Run the self-intersection test at all (it is the slowest check).
  bool self_intersections = true;
};

/// Computes the diagnostics of a (welded) mesh. Never throws on a bad mesh: defects are reported.
MeshReport check_mesh(const TriangleMesh& mesh, const MeshCheckOptions& options = {});

/// Options of repair_mesh; each repair can be switched off.
struct MeshRepairOptions {
  /// Absorb the faces with no area (absorb_degenerate_faces: collapse needles, split caps into
  /// their neighbours), which sdf and solve always do.
  bool remove_degenerate = true;
  /// Merge vertices closer than `stitch_tolerance` × bounding-box diagonal, closing cracks
  /// between pieces that were exported separately.
  bool stitch = true;
  /// Stitching distance as a fraction of the bounding-box diagonal (≤ 0 disables stitching).
  double stitch_tolerance = 1e-7;
  /// Make each orientable component consistently oriented, then flip closed components with
  /// negative volume so that normals point outward.
  bool orient_outward = true;
};

/// What repair_mesh changed.
struct MeshRepairLog {
  /// Degenerate faces absorbed, plus faces dropped because stitching collapsed them.
  std::int64_t removed_degenerate = 0;
  /// Vertices stitched into an earlier one within the tolerance.
  std::int64_t merged_vertices = 0;
  /// Triangles reversed to make the orientation consistent and outward.
  std::int64_t flipped_triangles = 0;
};

/// Applies the requested repairs and returns the repaired mesh; `log` receives the counts.
TriangleMesh repair_mesh(const TriangleMesh& mesh, const MeshRepairOptions& options, MeshRepairLog* log);

/// Per-triangle orientation that makes each orientable component consistent (flip[t] = true
/// means reverse triangle t), relative to the component's first triangle.
struct OrientationResult {
  /// One entry per triangle: true when it must be reversed to agree with its component's first triangle.
  std::vector<bool> flip;
  /// Edge-connected component of each triangle (zero-area ones join a component at a corner).
  std::vector<int> component;
  /// Number of components (the size of `orientable` and `closed`).
  std::int64_t components = 0;
  /// Components that admit no consistent orientation (their `flip` entries are a best effort).
  std::int64_t non_orientable_components = 0;
  /// Per component: it admits a consistent orientation.
  std::vector<bool> orientable;
  /// Per component: every edge of its non-degenerate triangles is used by exactly two triangles.
  std::vector<bool> closed;
};
/// Propagates orientation across the manifold edges of each component of `mesh` (see OrientationResult).
OrientationResult consistent_orientation(const TriangleMesh& mesh);

}  // namespace nlgeo
