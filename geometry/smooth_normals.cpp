#include <algorithm>
#include <cmath>
#include <numbers>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/smooth_normals.hpp>

namespace nlgeo {
namespace {

Vec3 unit_or_zero(const Vec3& v) {
  const double l = norm(v);
  return l > 0.0 ? (1.0 / l) * v : Vec3{0.0, 0.0, 0.0};
}

const Vec3& corner(const TriangleMesh& mesh, int t, int k) {
  return mesh.vertices[static_cast<std::size_t>(mesh.triangles[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)])];
}

// Interior angle of triangle t at its corner k.
double corner_angle(const TriangleMesh& mesh, int t, int k) {
  const Vec3& a = corner(mesh, t, k);
  const Vec3 u = corner(mesh, t, (k + 1) % 3) - a, v = corner(mesh, t, (k + 2) % 3) - a;
  const double lu = norm(u), lv = norm(v);
  if (!(lu > 0.0) || !(lv > 0.0)) return 0.0;
  return std::acos(std::clamp(dot(u, v) / (lu * lv), -1.0, 1.0));
}

}  // namespace

std::vector<std::array<Vec3, 3>> corner_normals(const TriangleMesh& mesh, double crease_degrees) {
  if (!(crease_degrees > 0.0 && crease_degrees <= 180.0))
    throw ParameterError("the crease angle must lie in (0, 180] degrees, got " + std::to_string(crease_degrees));
  const double cos_crease = std::cos(crease_degrees * std::numbers::pi / 180.0);
  const std::size_t nt = mesh.triangles.size();
  std::vector<Vec3> face(nt);
  for (std::size_t t = 0; t < nt; ++t) face[t] = unit_or_zero(triangle_area_normal(mesh, static_cast<int>(t)));
  // Vertex → (triangle, corner) uses.
  std::vector<std::vector<std::pair<int, int>>> uses(mesh.vertices.size());
  for (std::size_t t = 0; t < nt; ++t)
    for (int k = 0; k < 3; ++k)
      uses[static_cast<std::size_t>(mesh.triangles[t][static_cast<std::size_t>(k)])].emplace_back(static_cast<int>(t), k);
  std::vector<std::array<Vec3, 3>> out(nt);
  for (std::size_t t = 0; t < nt; ++t) {
    if (norm(face[t]) == 0.0) continue;
    for (int k = 0; k < 3; ++k) {
      Vec3 sum{0.0, 0.0, 0.0};
      for (const auto& [u, c] : uses[static_cast<std::size_t>(mesh.triangles[t][static_cast<std::size_t>(k)])]) {
        const Vec3& fu = face[static_cast<std::size_t>(u)];
        if (norm(fu) == 0.0 || dot(fu, face[t]) < cos_crease) continue;
        sum = sum + corner_angle(mesh, u, c) * fu;
      }
      const Vec3 n = unit_or_zero(sum);
      out[t][static_cast<std::size_t>(k)] = norm(n) > 0.0 ? n : face[t];
    }
  }
  return out;
}

Vec3 interpolated_normal(const TriangleMesh& mesh, const std::vector<std::array<Vec3, 3>>& corners, int t, const Vec3& p) {
  const Vec3 &a = corner(mesh, t, 0), &b = corner(mesh, t, 1), &c = corner(mesh, t, 2);
  // Barycentric coordinates from the sub-triangle areas (projected onto the face's normal).
  const Vec3 n = triangle_area_normal(mesh, t);
  const double area2 = dot(n, n);
  const auto& cn = corners[static_cast<std::size_t>(t)];
  if (!(area2 > 0.0)) return cn[0];
  double wa = dot(cross(b - p, c - p), n) / area2, wb = dot(cross(c - p, a - p), n) / area2;
  wa = std::clamp(wa, 0.0, 1.0);
  wb = std::clamp(wb, 0.0, 1.0 - wa);
  const double wc = 1.0 - wa - wb;
  const Vec3 m = unit_or_zero(wa * cn[0] + wb * cn[1] + wc * cn[2]);
  return norm(m) > 0.0 ? m : unit_or_zero(n);
}

}  // namespace nlgeo
