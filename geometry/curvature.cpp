#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <utility>

#include <nlgeo/geometry/curvature.hpp>
#include <nlgeo/geometry/errors.hpp>

namespace nlgeo {

namespace {

// A triangle is treated as zero-area when twice its area is at most this times its longest edge
// squared (roughly: its smallest angle is below 1e-12 rad). Cotangents of such angles are not
// representable in any useful way, so the triangle contributes no weights.
constexpr double kDegenerateRatio = 1e-12;

std::size_t idx(int i) { return static_cast<std::size_t>(i); }

// Vertices whose estimators are undefined (boundary or non-manifold), from the undirected edge use
// counts and the connectivity of each vertex fan.
std::vector<char> irregular_vertices(const TriangleMesh& mesh) {
  const std::size_t n = mesh.vertices.size();
  std::vector<char> irregular(n, 0);

  // Every edge must be used by exactly two triangles.
  std::vector<std::pair<int, int>> edges;
  edges.reserve(3 * mesh.triangles.size());
  for (const auto& tri : mesh.triangles) {
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0]) continue;  // ignored triangle
    for (int c = 0; c < 3; ++c) {
      const int a = tri[idx(c)], b = tri[idx((c + 1) % 3)];
      edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(edges.begin(), edges.end());
  for (std::size_t e = 0; e < edges.size();) {
    std::size_t end = e;
    while (end < edges.size() && edges[end] == edges[e]) ++end;
    if (end - e != 2) {
      irregular[idx(edges[e].first)] = 1;
      irregular[idx(edges[e].second)] = 1;
    }
    e = end;
  }

  // With every edge used twice, the link of a vertex is a union of cycles; it is a disk only when
  // that union is a single cycle. Count link components with a small union-find per vertex.
  std::vector<std::vector<std::pair<int, int>>> link(n);  // opposite edge of each incident triangle
  for (const auto& tri : mesh.triangles) {
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0]) continue;
    for (int c = 0; c < 3; ++c) {
      link[idx(tri[idx(c)])].emplace_back(tri[idx((c + 1) % 3)], tri[idx((c + 2) % 3)]);
    }
  }
  std::vector<int> local;   // link vertex ids of the current vertex
  std::vector<int> parent;  // union-find over positions in `local`
  for (std::size_t v = 0; v < n; ++v) {
    if (irregular[v] || link[v].empty()) continue;
    local.clear();
    for (const auto& [a, b] : link[v]) {
      local.push_back(a);
      local.push_back(b);
    }
    std::sort(local.begin(), local.end());
    local.erase(std::unique(local.begin(), local.end()), local.end());
    parent.resize(local.size());
    for (std::size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<int>(i);
    auto position = [&](int w) { return static_cast<int>(std::lower_bound(local.begin(), local.end(), w) - local.begin()); };
    auto find = [&](int i) {
      while (parent[idx(i)] != i) i = parent[idx(i)] = parent[idx(parent[idx(i)])];
      return i;
    };
    std::size_t components = local.size();
    for (const auto& [a, b] : link[v]) {
      const int ra = find(position(a)), rb = find(position(b));
      if (ra != rb) {
        parent[idx(ra)] = rb;
        --components;
      }
    }
    if (components != 1) irregular[v] = 1;
  }
  return irregular;
}

}  // namespace

VertexCurvature vertex_curvatures(const TriangleMesh& mesh) {
  const std::size_t n = mesh.vertices.size();
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (int corner : mesh.triangles[t]) {
      if (corner < 0 || idx(corner) >= n) {
        throw InputError("vertex_curvatures: triangle " + std::to_string(t) + " references vertex " + std::to_string(corner) +
                         " but the mesh has " + std::to_string(n) + " vertices; fix the face indices of the input mesh");
      }
      if (!all_finite(mesh.vertices[idx(corner)])) {
        throw InputError("vertex_curvatures: vertex " + std::to_string(corner) + " (used by triangle " + std::to_string(t) +
                         ") has a non-finite coordinate; clean the input mesh");
      }
    }
  }

  // Accumulators: cotangent Laplacian sum Σ (cot α + cot β)(x_i − x_j), angle-weighted normal,
  // angle sum and mixed area.
  std::vector<Vec3> laplacian(n, Vec3{0.0, 0.0, 0.0});
  std::vector<Vec3> normal(n, Vec3{0.0, 0.0, 0.0});
  std::vector<double> angle_sum(n, 0.0);
  std::vector<double> area(n, 0.0);
  std::vector<char> used(n, 0);

  for (const auto& tri : mesh.triangles) {
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0]) continue;  // no surface at all
    const std::array<Vec3, 3> x{mesh.vertices[idx(tri[0])], mesh.vertices[idx(tri[1])], mesh.vertices[idx(tri[2])]};
    // Edge c is opposite corner c: e[c] = x[c+2] − x[c+1].
    std::array<Vec3, 3> e;
    std::array<double, 3> len2;
    for (int c = 0; c < 3; ++c) {
      e[idx(c)] = x[idx((c + 2) % 3)] - x[idx((c + 1) % 3)];
      len2[idx(c)] = squared_norm(e[idx(c)]);
    }
    for (int corner : tri) used[idx(corner)] = 1;
    const double max_len2 = std::max({len2[0], len2[1], len2[2]});
    if (std::min({len2[0], len2[1], len2[2]}) == 0.0) continue;  // collapsed edge: angles undefined

    const Vec3 area_normal = cross(x[1] - x[0], x[2] - x[0]);
    const double twice_area = norm(area_normal);
    // Corner angle from atan2(|u × v|, u · v): accurate for all angles, exactly 0 or π for
    // collinear corners.
    std::array<double, 3> angle;
    std::array<double, 3> dot_at;  // (x[c+1] − x[c]) · (x[c+2] − x[c])
    for (int c = 0; c < 3; ++c) {
      const Vec3 u = x[idx((c + 1) % 3)] - x[idx(c)];
      const Vec3 v = x[idx((c + 2) % 3)] - x[idx(c)];
      dot_at[idx(c)] = dot(u, v);
      angle[idx(c)] = std::atan2(norm(cross(u, v)), dot_at[idx(c)]);
      angle_sum[idx(tri[idx(c)])] += angle[idx(c)];
    }
    if (twice_area <= kDegenerateRatio * max_len2) continue;  // zero-area: angles only

    const Vec3 unit_normal = (1.0 / twice_area) * area_normal;
    // cot of corner c = (u · v) / |u × v|, and |u × v| = twice_area at every corner.
    std::array<double, 3> cot;
    for (int c = 0; c < 3; ++c) cot[idx(c)] = dot_at[idx(c)] / twice_area;
    const double triangle_area_value = 0.5 * twice_area;
    const bool obtuse = dot_at[0] < 0.0 || dot_at[1] < 0.0 || dot_at[2] < 0.0;

    for (int c = 0; c < 3; ++c) {
      const int i = tri[idx(c)];
      const int c1 = (c + 1) % 3, c2 = (c + 2) % 3;
      const Vec3& xi = x[idx(c)];
      const Vec3& x1 = x[idx(c1)];
      const Vec3& x2 = x[idx(c2)];
      // Edge (i, c1) is opposite corner c2, edge (i, c2) opposite corner c1.
      laplacian[idx(i)] = laplacian[idx(i)] + cot[idx(c2)] * (xi - x1) + cot[idx(c1)] * (xi - x2);
      normal[idx(i)] = normal[idx(i)] + angle[idx(c)] * unit_normal;
      if (!obtuse) {
        // Voronoi area of corner c (Meyer et al. §3.3): ⅛ Σ cot(opposite angle) |edge|².
        area[idx(i)] += 0.125 * (cot[idx(c2)] * len2[idx(c2)] + cot[idx(c1)] * len2[idx(c1)]);
      } else {
        area[idx(i)] += dot_at[idx(c)] < 0.0 ? 0.5 * triangle_area_value : 0.25 * triangle_area_value;
      }
    }
  }

  const std::vector<char> irregular = irregular_vertices(mesh);
  VertexCurvature out;
  out.mean.assign(n, 0.0);
  out.gaussian.assign(n, 0.0);
  out.mixed_area = area;
  for (std::size_t v = 0; v < n; ++v) {
    if (!used[v] || irregular[v] || !(area[v] > 0.0)) continue;
    // |K(x_i)| = |Σ (cot α + cot β)(x_i − x_j)| / (2 A_i) and H = ½ |K(x_i)|.
    const double magnitude = norm(laplacian[v]) / (4.0 * area[v]);
    const double sign = dot(laplacian[v], normal[v]) < 0.0 ? -1.0 : 1.0;
    out.mean[v] = sign * magnitude;
    out.gaussian[v] = (2.0 * std::numbers::pi - angle_sum[v]) / area[v];
  }
  return out;
}

CurvatureAt curvature_at(const TriangleMesh& mesh, const VertexCurvature& curvature, int triangle, const Vec3& point) {
  if (triangle < 0 || idx(triangle) >= mesh.triangles.size()) {
    throw ParameterError("curvature_at: triangle index " + std::to_string(triangle) + " is outside [0, " +
                         std::to_string(mesh.triangles.size()) + ")");
  }
  const std::size_t n = mesh.vertices.size();
  if (curvature.mean.size() != n || curvature.gaussian.size() != n) {
    throw ParameterError("curvature_at: curvature holds " + std::to_string(curvature.mean.size()) + " mean and " +
                         std::to_string(curvature.gaussian.size()) + " Gaussian values but the mesh has " + std::to_string(n) +
                         " vertices; pass vertex_curvatures(mesh) of this mesh");
  }
  if (!all_finite(point)) throw ParameterError("curvature_at: query point is not finite");

  const auto& tri = mesh.triangles[idx(triangle)];
  for (int corner : tri) {
    if (corner < 0 || idx(corner) >= n) {
      throw ParameterError("curvature_at: triangle " + std::to_string(triangle) + " references vertex " + std::to_string(corner) +
                           " but the mesh has " + std::to_string(n) + " vertices");
    }
  }
  const Vec3& a = mesh.vertices[idx(tri[0])];
  const Vec3& b = mesh.vertices[idx(tri[1])];
  const Vec3& c = mesh.vertices[idx(tri[2])];

  // Barycentric weights of the closest point q (Ericson 3.4, Cramer's rule on the Gram matrix).
  Vec3 q;
  point_triangle_squared_distance(point, a, b, c, &q);
  const Vec3 v0 = b - a, v1 = c - a, v2 = q - a;
  const double d00 = dot(v0, v0), d01 = dot(v0, v1), d11 = dot(v1, v1);
  const double d20 = dot(v2, v0), d21 = dot(v2, v1);
  const double denom = d00 * d11 - d01 * d01;
  std::array<double, 3> w{1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0};
  // denom = |v0 × v1|² = (twice the area)²; same zero-area test as vertex_curvatures.
  const double max_len2 = std::max({d00, d11, squared_norm(c - b)});
  if (denom > kDegenerateRatio * kDegenerateRatio * max_len2 * max_len2) {
    const double wb = std::clamp((d11 * d20 - d01 * d21) / denom, 0.0, 1.0);
    const double wc = std::clamp((d00 * d21 - d01 * d20) / denom, 0.0, 1.0 - wb);
    w = {1.0 - wb - wc, wb, wc};
  }
  CurvatureAt out;
  for (int k = 0; k < 3; ++k) {
    out.mean += w[idx(k)] * curvature.mean[idx(tri[idx(k)])];
    out.gaussian += w[idx(k)] * curvature.gaussian[idx(tri[idx(k)])];
  }
  return out;
}

double layer_jacobian(double mean, double gaussian, double s) {
  const double j = 1.0 + s * (2.0 * mean + gaussian * s);
  if (std::isnan(j)) return j;
  return std::max(j, kMinLayerJacobian);
}

}  // namespace nlgeo
