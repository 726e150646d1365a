// Small fixed-size 3-vector used across the public API.
//
// A plain value type keeps public headers free of Eigen/OpenVDB/CGAL; the heavy libraries convert
// at their .cpp boundaries. Lower-dimensional problems use the leading components (1D: x; 2D: x, y)
// and leave the rest at zero.
#pragma once

#include <array>
#include <cmath>

namespace nlgeo {

/// A point (world units) or a vector (x, y, z); 1D and 2D problems leave the trailing components at zero.
using Vec3 = std::array<double, 3>;

/// Component-wise sum a + b.
inline Vec3 operator+(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
/// Component-wise difference a − b.
inline Vec3 operator-(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
/// The vector a scaled by s.
inline Vec3 operator*(double s, const Vec3& a) { return {s * a[0], s * a[1], s * a[2]}; }
/// The vector a scaled by s (same as s * a).
inline Vec3 operator*(const Vec3& a, double s) { return s * a; }
/// Scalar product a · b.
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
/// Vector product a × b (right-handed).
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
/// Euclidean length |a|.
inline double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
/// Squared length |a|² = a · a (no square root).
inline double squared_norm(const Vec3& a) { return dot(a, a); }
/// Unit vector along a; returns a unchanged when |a| == 0 (callers decide what a zero vector means).
inline Vec3 normalized(const Vec3& a) {
  const double n = norm(a);
  return n > 0.0 ? (1.0 / n) * a : a;
}
/// Whether all three components are finite (no NaN, no ±∞).
inline bool all_finite(const Vec3& a) { return std::isfinite(a[0]) && std::isfinite(a[1]) && std::isfinite(a[2]); }

}  // namespace nlgeo
