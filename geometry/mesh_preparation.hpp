// Preparing a loaded mesh for a signed distance: the stage `nlgeo sdf` and `nlgeo solve` share,
// so both treat a dirty mesh the same way and report the same things.
//
//   check → [repair, when asked] → orient every component outward (always; counted) → refuse a
//   surface that encloses nothing → remove faces buried inside overlapping parts
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "geometry/mesh_check.hpp"
#include "geometry/triangle_mesh.hpp"

namespace nlgeo {

/// Options of prepare_mesh.
struct MeshPreparationOptions {
  /// Also remove zero-area faces and stitch vertices closer than 1e-7 of the diagonal
  /// (repair_mesh), as `nlgeo check --repair`. Orientation is fixed with or without it.
  bool repair = false;
  /// Run CGAL's self-intersection test (the slowest check). Without it overlapping parts are not
  /// detected, so their buried faces stay.
  bool self_intersections = true;
};

/// What preparation changed, for the report.
struct MeshPreparationLog {
  /// repair_mesh's counts (zero unless options.repair).
  MeshRepairLog repairs;
  /// Triangles reversed by the automatic orientation (check.orientation has the reasons).
  std::int64_t reversed_triangles = 0;
  /// Faces inside another closed part of a self-intersecting mesh, removed (buried_triangles).
  std::int64_t buried_triangles_removed = 0;
};

/// A mesh ready for the signed distance, with its check.
struct PreparedMesh {
  TriangleMesh mesh;
  /// The check of the mesh as loaded (after repair, when asked): defects, orientation, usability.
  /// `defect_triangles` are renumbered to `mesh` (buried faces gone).
  MeshReport check;
  MeshPreparationLog log;
  /// One line per change made (the run's warnings), e.g. "reversed 8 triangles: ...".
  std::vector<std::string> changes;
};

/// Runs the preparation (see the file comment).
/// @param name the mesh as messages name it.
/// @throw InputError when the surface cannot define a domain (it encloses nothing, or is
///        non-orientable), naming the reason and what to do.
PreparedMesh prepare_mesh(TriangleMesh mesh, const std::string& name, const MeshPreparationOptions& options = {});

}  // namespace nlgeo
