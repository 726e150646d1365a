// Triangle meshes of shapes whose truth is known, for studies of how well a mesh stands for a
// smooth part (docs/design.md section 6, "A smooth surface from a mesh"). Every vertex lies on the
// true surface; the meshes are closed, welded and outward oriented.
#pragma once

#include "geometry/triangle_mesh.hpp"

namespace nlgeo {

/// An ellipsoid with the given semi-axes along x, y, z: a cube's six faces cut into n × n squares
/// (two triangles each, equal-angle spacing) and pushed onto the surface. 12 n² triangles.
/// @throw ParameterError for n < 1 or a non-positive semi-axis.
TriangleMesh tessellate_ellipsoid(const Vec3& center, const Vec3& semi_axes, int n);

/// A torus about the z axis (major radius R, minor r < R): an n_major × n_minor grid of the angles.
TriangleMesh tessellate_torus(const Vec3& center, double major_radius, double minor_radius, int n_major, int n_minor);

/// A capped cylinder about the z axis: n segments around, rings along the side about as far apart
/// as the segments, each cap a fan around its centre.
TriangleMesh tessellate_cylinder(const Vec3& center, double radius, double half_length, int n);

}  // namespace nlgeo
