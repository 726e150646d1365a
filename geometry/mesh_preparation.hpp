// Preparing a loaded mesh for a signed distance: the stage `nlgeo sdf` and `nlgeo solve` share,
// so both treat a dirty mesh the same way and report the same things.
//
//   absorb faces with no area (always) → [stitch, with repair] → check → refuse a surface that
//   encloses nothing → orient every component outward (always; counted) → [fill holes: the small
//   ones, all with repair, or none] → remove faces buried inside overlapping parts → recount the
//   check on the mesh as prepared
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlgeo/geometry/degenerate_faces.hpp>
#include <nlgeo/geometry/hole_filling.hpp>
#include <nlgeo/geometry/mesh_check.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>

namespace nlgeo {

/// Options of prepare_mesh.
struct MeshPreparationOptions {
  /// Also stitch vertices closer than 1e-7 of the diagonal (repair_mesh), as `nlgeo check
  /// --repair`. Faces with no area are absorbed and orientation is fixed with or without it.
  bool repair = false;
  /// Run CGAL's self-intersection test (the slowest check). Without it overlapping parts are not
  /// detected, so their buried faces stay.
  bool self_intersections = true;
  /// Which holes to fill (geometry/hole_filling): `nlgeo sdf` none (the field of the open mesh
  /// itself, signed by the winding number), `nlgeo solve` the small ones; `repair` fills all.
  HoleFilling fill_holes = HoleFilling::none;
};

/// What preparation changed, for the report.
struct MeshPreparationLog {
  /// Faces with no area absorbed into their neighbours (absorb_degenerate_faces), always.
  DegenerateFaceLog degenerate;
  /// repair_mesh's counts (zero unless options.repair).
  MeshRepairLog repairs;
  /// Triangles reversed by the automatic orientation (check.orientation has the reasons).
  std::int64_t reversed_triangles = 0;
  /// Faces inside another closed part of a self-intersecting mesh, removed (buried_triangles).
  std::int64_t buried_triangles_removed = 0;
  /// Every hole of an open mesh, filled or not, when holes were to be filled.
  std::vector<HoleReport> holes;
};

/// A mesh ready for the signed distance, with its check.
struct PreparedMesh {
  /// The mesh the run uses: degenerate faces absorbed, stitched when asked, oriented outward, holes
  /// filled, buried faces removed.
  TriangleMesh mesh;
  /// The check of the mesh as prepared (the one the run uses: absorbed, oriented, filled, buried
  /// faces gone), with the self-intersection test of the mesh as loaded. `defect_triangles` are
  /// the defects left: open and non-manifold edges and self-intersecting faces.
  MeshReport check;
  /// Counts of what each step changed.
  MeshPreparationLog log;
  /// One line per change made (the run's warnings), e.g. "reversed 8 triangles: ...".
  std::vector<std::string> changes;
};

/// Runs the preparation (see the file comment).
/// @param mesh    the mesh as loaded (load_mesh), taken by value: moved in, prepared and returned in PreparedMesh::mesh.
/// @param name    the mesh as messages name it.
/// @param options stitching (`repair`), the self-intersection test and which holes to fill.
/// @return the prepared mesh, its check and what each step changed.
/// @throw InputError when the surface cannot define a domain (it encloses nothing, or is
///        non-orientable), naming the reason and what to do.
PreparedMesh prepare_mesh(TriangleMesh mesh, const std::string& name, const MeshPreparationOptions& options = {});

}  // namespace nlgeo
