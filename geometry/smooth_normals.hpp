// Smooth normals of a triangle mesh at surface points, for boundary data n(p) (docs/design.md section
// 5: boundary expressions read the outward normal at the closest point).
//
// On a mesh that approximates a smooth surface, the face normal jumps from facet to facet; data
// g(p, n) evaluated with it carry that noise into the boundary layer, where its quadrature depends
// on how the grid meets each facet (measured: the L2 error of a pure-Neumann manufactured solution
// on a 73 728-triangle torus varied 1.0e-2 … 3.0e-2 over sub-voxel shifts with the face normal,
// 1.63e-2 … 1.69e-2 with the exact one). Interpolating per-corner normals removes the jumps; a
// crease angle keeps CAD edges sharp (smoothing groups, as CAD exporters do).
#pragma once

#include <array>
#include <vector>

#include <nlgeo/geometry/triangle_mesh.hpp>

namespace nlgeo {

/// Per-corner normals: corner k of triangle t gets the angle-weighted mean of the unit normals of
/// the triangles around its vertex whose normal is within `crease_degrees` of t's own (t
/// included), normalised. Zero-area triangles get zero corner normals and do not contribute.
/// @param mesh            welded triangle mesh, consistently oriented for the result to be.
/// @param crease_degrees  dihedral angle above which an edge stays sharp, in (0, 180].
/// @return one {n0, n1, n2} per triangle. @throw ParameterError for a crease angle out of range.
std::vector<std::array<Vec3, 3>> corner_normals(const TriangleMesh& mesh, double crease_degrees = 30.0);

/// The normal at point p of triangle t: its corner normals interpolated linearly (barycentric
/// coordinates of p, clamped to the triangle) and normalised; the face normal where that vanishes.
Vec3 interpolated_normal(const TriangleMesh& mesh, const std::vector<std::array<Vec3, 3>>& corners, int t, const Vec3& p);

}  // namespace nlgeo
