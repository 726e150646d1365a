// Faces that carry no area, absorbed into the surface they lie in, before anything reads the mesh.
//
// A zero-area face is no part of the surface, but it is part of the mesh's connectivity: a
// collapsed face (two corners at one vertex) makes the mesh look open to a test of directed
// edges, and a cap (a corner on the opposite edge, as CAD exports leave at T-junctions) leaves
// that edge with a face on one side only once it is dropped. Either one turns a closed part into
// an "open" one: its sign then comes from the winding number and its surface stays the
// polyhedron, so a handful of faces with no area changes the solution (docs/design.md section 9).
//
// A face is degenerate when its height over its longest edge is at most `tolerance` (world
// units; exactly collinear or coincident corners always are). Each is absorbed so that the
// surface keeps its shape to within that tolerance and stays closed where it was:
//   - a needle (an edge no longer than the tolerance) collapses that edge: its two vertices
//     merge, and every face that then repeats a vertex is dropped;
//   - a cap (corner c on its longest edge ab) splits each face across ab at c, then is dropped,
//     as an edge flip removes it from a halfedge mesh.
// Repeated until no degenerate face is left (a split can expose another cap), at most a fixed
// number of rounds. Deterministic: faces are visited in order, merged vertices keep the lowest
// index's position. Vertices no face uses any more are removed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlgeo/geometry/triangle_mesh.hpp>

namespace nlgeo {

/// What absorb_degenerate_faces changed, and where.
struct DegenerateFaceLog {
  /// Degenerate faces in the mesh as given (before any change).
  std::int64_t degenerate_faces = 0;
  /// Of them, with two corners at one vertex or within the tolerance (needles).
  std::int64_t needles = 0;
  /// Of them, with a corner on the opposite edge (caps, including collinear zero-area faces).
  std::int64_t caps = 0;
  /// Vertices merged into another by needle collapses.
  std::int64_t merged_vertices = 0;
  /// Faces split across a cap's long edge (each into two).
  std::int64_t split_faces = 0;
  /// Faces removed (degenerate ones, and any a collapse made degenerate).
  std::int64_t removed_faces = 0;
  /// Centroids of the degenerate faces of the mesh as given, at most 16 (for a report).
  std::vector<Vec3> where;
  /// Whether the mesh was modified at all (faces removed or split, or vertices merged); counting
  /// degenerate faces alone does not count as a change.
  bool changed() const { return removed_faces > 0 || merged_vertices > 0 || split_faces > 0; }
};

/// What the log says, as one line of a run's warnings: "absorbed 200 faces with no area (200
/// needles collapsed, 0 caps split into their neighbours), first at (x, y, z); ...".
std::string describe(const DegenerateFaceLog& log);

/// Whether triangle t is degenerate: its height over its longest edge at most `tolerance`
/// (world units), or two of its corners the same vertex.
bool is_degenerate_face(const TriangleMesh& mesh, int t, double tolerance);

/// The tolerance sdf and solve absorb with: 1e-7 of the bounding box's diagonal (as stitching),
/// far below any grid spacing of the part.
double degenerate_face_tolerance(const TriangleMesh& mesh);

/// Absorbs the degenerate faces of `mesh` (see the file comment) and returns the mesh without
/// them. Regions follow the faces (a split face keeps its region).
/// @param mesh      the mesh as loaded; not modified (a mesh without degenerate faces comes back as it is).
/// @param tolerance world units, ≥ 0 (0: exactly zero-area faces only); degenerate_face_tolerance() gives the
///                  one sdf and solve use.
/// @param log       receives what changed (optional).
/// @return the mesh with its degenerate faces absorbed and the vertices no face uses removed.
TriangleMesh absorb_degenerate_faces(const TriangleMesh& mesh, double tolerance, DegenerateFaceLog* log = nullptr);

}  // namespace nlgeo
