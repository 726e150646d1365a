#include "geometry/tessellation.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "geometry/errors.hpp"

namespace nlgeo {

namespace {

// Turns every triangle when the mesh encloses negative volume, so that it faces outward.
TriangleMesh outward(TriangleMesh mesh) {
  if (signed_volume(mesh) < 0.0)
    for (auto& t : mesh.triangles) std::swap(t[1], t[2]);
  mesh.triangle_region.assign(mesh.triangles.size(), 0);
  mesh.region_names = {"surface"};
  return mesh;
}

void quad(TriangleMesh& mesh, int a, int b, int c, int d) {
  mesh.triangles.push_back({a, b, c});
  mesh.triangles.push_back({a, c, d});
}

void check_count(int n, const char* what) {
  if (n < 1) throw ParameterError(std::string(what) + " must be at least 1, got " + std::to_string(n));
}

}  // namespace

TriangleMesh tessellate_ellipsoid(const Vec3& center, const Vec3& semi_axes, int n) {
  check_count(n, "tessellation count");
  for (double a : semi_axes)
    if (!(a > 0.0)) throw ParameterError("ellipsoid semi-axes must be positive");
  // Equal-angle coordinates on the cube face, exactly ±1 at its edges so that faces weld.
  const auto g = [n](int i) {
    if (i == 0) return -1.0;
    if (i == n) return 1.0;
    return std::tan(0.25 * std::numbers::pi * (-1.0 + 2.0 * i / n));
  };
  TriangleMesh mesh;
  for (int axis = 0; axis < 3; ++axis) {
    for (double side : {-1.0, 1.0}) {
      const int first = static_cast<int>(mesh.vertices.size());
      for (int i = 0; i <= n; ++i) {
        for (int j = 0; j <= n; ++j) {
          Vec3 c{};
          c[static_cast<std::size_t>(axis)] = side;
          c[static_cast<std::size_t>((axis + 1) % 3)] = g(i);
          c[static_cast<std::size_t>((axis + 2) % 3)] = g(j);
          const Vec3 u = normalized(c);
          mesh.vertices.push_back({center[0] + semi_axes[0] * u[0], center[1] + semi_axes[1] * u[1], center[2] + semi_axes[2] * u[2]});
        }
      }
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          const int a = first + i * (n + 1) + j;
          if (side > 0.0) quad(mesh, a, a + n + 1, a + n + 2, a + 1);
          else quad(mesh, a, a + 1, a + n + 2, a + n + 1);
        }
      }
    }
  }
  return outward(weld_identical_vertices(mesh));
}

TriangleMesh tessellate_torus(const Vec3& center, double major_radius, double minor_radius, int n_major, int n_minor) {
  check_count(n_major - 2, "torus segments around the axis minus 2");
  check_count(n_minor - 2, "torus segments around the tube minus 2");
  if (!(minor_radius > 0.0 && major_radius > minor_radius)) throw ParameterError("torus radii must satisfy 0 < r < R");
  TriangleMesh mesh;
  for (int i = 0; i < n_major; ++i) {
    const double a = 2.0 * std::numbers::pi * i / n_major;
    for (int j = 0; j < n_minor; ++j) {
      const double b = 2.0 * std::numbers::pi * j / n_minor;
      const double rho = major_radius + minor_radius * std::cos(b);
      mesh.vertices.push_back({center[0] + rho * std::cos(a), center[1] + rho * std::sin(a), center[2] + minor_radius * std::sin(b)});
    }
  }
  const auto id = [&](int i, int j) { return ((i + n_major) % n_major) * n_minor + (j + n_minor) % n_minor; };
  for (int i = 0; i < n_major; ++i)
    for (int j = 0; j < n_minor; ++j) quad(mesh, id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
  return outward(std::move(mesh));
}

TriangleMesh tessellate_cylinder(const Vec3& center, double radius, double half_length, int n) {
  check_count(n - 2, "cylinder segments minus 2");
  if (!(radius > 0.0 && half_length > 0.0)) throw ParameterError("cylinder radius and half length must be positive");
  const int rings = std::max(1, static_cast<int>(std::lround(2.0 * half_length / (2.0 * std::numbers::pi * radius / n))));
  TriangleMesh mesh;
  for (int k = 0; k <= rings; ++k) {
    const double z = center[2] - half_length + 2.0 * half_length * k / rings;
    for (int i = 0; i < n; ++i) {
      const double a = 2.0 * std::numbers::pi * i / n;
      mesh.vertices.push_back({center[0] + radius * std::cos(a), center[1] + radius * std::sin(a), z});
    }
  }
  const auto id = [&](int k, int i) { return k * n + (i + n) % n; };
  for (int k = 0; k < rings; ++k)
    for (int i = 0; i < n; ++i) quad(mesh, id(k, i), id(k, i + 1), id(k + 1, i + 1), id(k + 1, i));
  const int bottom = static_cast<int>(mesh.vertices.size());
  mesh.vertices.push_back({center[0], center[1], center[2] - half_length});
  mesh.vertices.push_back({center[0], center[1], center[2] + half_length});
  for (int i = 0; i < n; ++i) {
    mesh.triangles.push_back({bottom, id(0, i + 1), id(0, i)});
    mesh.triangles.push_back({bottom + 1, id(rings, i), id(rings, i + 1)});
  }
  return outward(std::move(mesh));
}

}  // namespace nlgeo
