// How well a mesh stands for the part it was made from (docs/design.md section 6, "A smooth
// surface from a mesh"): the polyhedron and the smooth surface through the same vertices,
// measured against shapes whose truth is known, at several tessellations.
#pragma once

#include <string>
#include <vector>

#include <nlgeo/geometry/surface_query.hpp>

namespace nlgeo {

/// Errors of one surface reading (the flat polyhedron or the smooth surface) of one mesh.
struct SurfaceErrors {
  /// @var s_max
  /// Over the sample points: max |s − s*|, world units.
  /// @var s_rms
  /// Over the sample points: RMS |s − s*|, world units.
  /// @var normal_max
  /// Over the sample points: max |n − n*| (the normal at the closest point for a foot inside a
  /// face; ∇s at edges), unitless.
  double s_max = 0.0, s_rms = 0.0, normal_max = 0.0;
  /// RMS |H − H*| of the mean curvature at the closest point, over the samples whose true closest
  /// point lies inside a smooth face (flat: the mesh's vertex curvatures, Meyer et al., interpolated).
  double mean_curvature_rms = 0.0;
  /// Relative error |V − V*|/V* of the enclosed volume.
  double volume = 0.0, area = 0.0;  ///< Relative error |A − A*|/A* of the area.
  /// @var order_s
  /// Observed order of s_max in the mesh's edge length against the previous record of the same
  /// shape: log(e_prev/e)/log(edge_prev/edge); 0 for the first record or when an error is 0.
  /// @var order_normal
  /// Observed order of normal_max, as order_s.
  /// @var order_curvature
  /// Observed order of mean_curvature_rms, as order_s.
  /// @var order_volume
  /// Observed order of the volume error, as order_s.
  double order_s = 0.0, order_normal = 0.0, order_curvature = 0.0, order_volume = 0.0;
};

/// One tessellation of one shape in surface_study: the mesh and both readings' errors.
struct SurfaceRecord {
  /// The shape's name as passed to surface_study ("ball", "ellipsoid", "torus", "cylinder").
  std::string shape;
  /// The tessellation count n (see surface_study for what it counts per shape).
  int n = 0;
  /// The mesh's mean edge length, world units.
  double edge = 0.0;
  /// Triangles of the tessellated mesh.
  std::size_t triangles = 0, samples = 0;  ///< Sample points the errors are measured at.
  /// Errors of the polyhedron (the exact distance to the mesh, vertex curvatures).
  SurfaceErrors flat, smooth;  ///< Errors of the smooth surface through the same vertices (crease angle 30°).
  /// Wall-clock time to build and measure this record, seconds.
  double seconds = 0.0;
};

/// For `shape` ("ball" of radius 1, "ellipsoid" with semi-axes 1, 0.7, 0.5, "torus" R = 1,
/// r = 0.4, "cylinder" radius 0.5 and height 1.2) and each count n (cube-face squares for the ball
/// and ellipsoid, 3n × n for the torus, 4n segments for the cylinder): tessellates it, reads the
/// mesh as a polyhedron and as a smooth surface (crease angle 30°), and measures both at `samples`
/// random points (fixed seed) within 0.05 of the true surface.
/// @throw ParameterError for an unknown shape.
std::vector<SurfaceRecord> surface_study(const std::string& shape, const std::vector<int>& counts, std::size_t samples = 20000);

/// The truth of an ellipsoid centred at 0 with the given semi-axes, near its surface (|s| below its
/// smallest radius of curvature): s, n, p by bisection on the Lagrange multiplier; `mean` and
/// `gaussian` receive the curvatures at p when not null.
SurfacePoint ellipsoid_truth(const Vec3& semi_axes, const Vec3& x, double* mean = nullptr, double* gaussian = nullptr);

}  // namespace nlgeo
