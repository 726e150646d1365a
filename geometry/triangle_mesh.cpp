#include <algorithm>
#include <cstring>
#include <limits>
#include <map>

#include <nlgeo/geometry/triangle_mesh.hpp>

namespace nlgeo {

double BoundingBox::max_extent() const { return std::max({max[0] - min[0], max[1] - min[1], max[2] - min[2]}); }

double BoundingBox::diagonal() const { return norm(max - min); }

BoundingBox bounding_box(const TriangleMesh& mesh) {
  if (mesh.triangles.empty()) return {};
  constexpr double inf = std::numeric_limits<double>::infinity();
  BoundingBox box{{inf, inf, inf}, {-inf, -inf, -inf}};
  for (const auto& tri : mesh.triangles) {
    for (int corner : tri) {
      const Vec3& v = mesh.vertices[static_cast<std::size_t>(corner)];
      for (int k = 0; k < 3; ++k) {
        box.min[k] = std::min(box.min[k], v[k]);
        box.max[k] = std::max(box.max[k], v[k]);
      }
    }
  }
  return box;
}

Vec3 triangle_area_normal(const TriangleMesh& mesh, int t) {
  const auto& tri = mesh.triangles[static_cast<std::size_t>(t)];
  const Vec3& a = mesh.vertices[static_cast<std::size_t>(tri[0])];
  const Vec3& b = mesh.vertices[static_cast<std::size_t>(tri[1])];
  const Vec3& c = mesh.vertices[static_cast<std::size_t>(tri[2])];
  return cross(b - a, c - a);
}

Vec3 triangle_centroid(const TriangleMesh& mesh, int t) {
  const auto& tri = mesh.triangles[static_cast<std::size_t>(t)];
  return (1.0 / 3.0) * (mesh.vertices[static_cast<std::size_t>(tri[0])] + mesh.vertices[static_cast<std::size_t>(tri[1])] +
                        mesh.vertices[static_cast<std::size_t>(tri[2])]);
}

double triangle_area(const TriangleMesh& mesh, int t) { return 0.5 * norm(triangle_area_normal(mesh, t)); }

double surface_area(const TriangleMesh& mesh) {
  double area = 0.0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) area += triangle_area(mesh, static_cast<int>(t));
  return area;
}

double signed_volume(const TriangleMesh& mesh) {
  double six_volume = 0.0;
  for (const auto& tri : mesh.triangles) {
    const Vec3& a = mesh.vertices[static_cast<std::size_t>(tri[0])];
    const Vec3& b = mesh.vertices[static_cast<std::size_t>(tri[1])];
    const Vec3& c = mesh.vertices[static_cast<std::size_t>(tri[2])];
    six_volume += dot(a, cross(b, c));
  }
  return six_volume / 6.0;
}

TriangleMesh weld_identical_vertices(const TriangleMesh& mesh) {
  // Key on the exact bit pattern: welding is by identity, never by tolerance, so it cannot merge
  // two distinct features of a fine mesh. (-0.0 and 0.0 are unified first.)
  auto key = [](const Vec3& v) {
    std::array<std::uint64_t, 3> bits{};
    for (int k = 0; k < 3; ++k) {
      const double c = v[k] == 0.0 ? 0.0 : v[k];
      std::memcpy(&bits[k], &c, sizeof(double));
    }
    return bits;
  };
  std::map<std::array<std::uint64_t, 3>, int> index_of;
  std::vector<int> remap(mesh.vertices.size(), -1);
  TriangleMesh out;
  out.region_names = mesh.region_names;
  out.triangle_region = mesh.triangle_region;
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    auto [it, inserted] = index_of.emplace(key(mesh.vertices[v]), static_cast<int>(out.vertices.size()));
    if (inserted) out.vertices.push_back(mesh.vertices[v]);
    remap[v] = it->second;
  }
  out.triangles.reserve(mesh.triangles.size());
  for (const auto& tri : mesh.triangles) {
    out.triangles.push_back(
        {remap[static_cast<std::size_t>(tri[0])], remap[static_cast<std::size_t>(tri[1])], remap[static_cast<std::size_t>(tri[2])]});
  }
  return out;
}

std::unordered_map<std::uint64_t, std::vector<int>> edge_triangles(const TriangleMesh& mesh, const std::function<bool(int)>& keep) {
  std::unordered_map<std::uint64_t, std::vector<int>> users;
  for (int t = 0; t < static_cast<int>(mesh.triangles.size()); ++t) {
    if (keep && !keep(t)) continue;
    const auto& tri = mesh.triangles[static_cast<std::size_t>(t)];
    for (std::size_t k = 0; k < 3; ++k) users[edge_key(tri[k], tri[(k + 1) % 3])].push_back(t);
  }
  return users;
}

double point_triangle_squared_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, Vec3* closest, int* feature) {
  int f = 0;
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  Vec3 q;
  if (d1 <= 0.0 && d2 <= 0.0) {
    q = a;
    f = 1;
  } else {
    const Vec3 bp = p - b;
    const double d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0.0 && d4 <= d3) {
      q = b;
      f = 2;
    } else {
      const double vc = d1 * d4 - d3 * d2;
      if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
        q = a + (d1 / (d1 - d3)) * ab;
        f = 4;
      } else {
        const Vec3 cp = p - c;
        const double d5 = dot(ab, cp), d6 = dot(ac, cp);
        if (d6 >= 0.0 && d5 <= d6) {
          q = c;
          f = 3;
        } else {
          const double vb = d5 * d2 - d1 * d6;
          if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
            q = a + (d2 / (d2 - d6)) * ac;
            f = 6;
          } else {
            const double va = d3 * d6 - d5 * d4;
            if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
              q = b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
              f = 5;
            } else {
              const double denom = 1.0 / (va + vb + vc);
              q = a + (vb * denom) * ab + (vc * denom) * ac;
            }
          }
        }
      }
    }
  }
  if (closest) *closest = q;
  if (feature) *feature = f;
  return squared_norm(p - q);
}

}  // namespace nlgeo
