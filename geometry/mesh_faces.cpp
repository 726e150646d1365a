#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <numeric>
#include <unordered_map>

#include <nlgeo/geometry/mesh_faces.hpp>

namespace nlgeo {

namespace {

int find_root(std::vector<int>& parent, int a) {
  while (parent[static_cast<std::size_t>(a)] != a) {
    parent[static_cast<std::size_t>(a)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(a)])];
    a = parent[static_cast<std::size_t>(a)];
  }
  return a;
}

}  // namespace

int crease_patches(const TriangleMesh& mesh, double crease_degrees, std::vector<int>& patch_of_triangle) {
  const std::size_t count = mesh.triangles.size();
  std::vector<Vec3> normal(count, Vec3{0.0, 0.0, 0.0});
  std::vector<char> usable(count, 0);
  for (std::size_t t = 0; t < count; ++t) {
    const Vec3 an = triangle_area_normal(mesh, static_cast<int>(t));
    const double len = norm(an);
    if (!(len > 0.0)) continue;
    normal[t] = (1.0 / len) * an;
    usable[t] = 1;
  }
  // Edge → the triangles using it; an edge of exactly two usable triangles may join them.
  const auto users = edge_triangles(mesh, [&](int t) { return usable[static_cast<std::size_t>(t)] != 0; });
  std::vector<int> parent(count);
  std::iota(parent.begin(), parent.end(), 0);
  const double smooth = std::cos(crease_degrees * std::numbers::pi / 180.0);
  for (const auto& [edge, tris] : users) {
    if (tris.size() != 2) continue;
    const auto a = static_cast<std::size_t>(tris[0]), b = static_cast<std::size_t>(tris[1]);
    if (dot(normal[a], normal[b]) < smooth) continue;
    parent[static_cast<std::size_t>(find_root(parent, tris[0]))] = find_root(parent, tris[1]);
  }
  // Number the patches in the order of their first triangle: deterministic.
  patch_of_triangle.assign(count, -1);
  std::vector<int> label(count, -1);
  int patches = 0;
  for (std::size_t t = 0; t < count; ++t) {
    if (!usable[t]) continue;
    const auto root = static_cast<std::size_t>(find_root(parent, static_cast<int>(t)));
    if (label[root] < 0) label[root] = patches++;
    patch_of_triangle[t] = label[root];
  }
  return patches;
}

MeshFaces::MeshFaces(const TriangleMesh& mesh, const ExactDistance& exact, const DistanceField& base, double crease_degrees,
                     std::function<Vec3(int, const Vec3&)> surface_normal, const SmoothSurface* smooth)
    : mesh_(mesh), exact_(exact), base_(base), surface_normal_(std::move(surface_normal)), smooth_(smooth) {
  patches_ = crease_patches(mesh, crease_degrees, patch_);
  triangles_of_patch_.resize(static_cast<std::size_t>(patches_));
  for (std::size_t t = 0; t < patch_.size(); ++t)
    if (patch_[t] >= 0) triangles_of_patch_[static_cast<std::size_t>(patch_[t])].push_back(static_cast<int>(t));
}

FaceSample MeshFaces::sample(int triangle, const Vec3& x) const {
  const auto& tri = mesh_.triangles[static_cast<std::size_t>(triangle)];
  Vec3 p;
  point_triangle_squared_distance(x, mesh_.vertices[static_cast<std::size_t>(tri[0])], mesh_.vertices[static_cast<std::size_t>(tri[1])],
                                  mesh_.vertices[static_cast<std::size_t>(tri[2])], &p);
  FaceSample f;
  f.region = mesh_.triangle_region.empty() ? 0 : mesh_.triangle_region[static_cast<std::size_t>(triangle)];
  if (smooth_ != nullptr) {
    const auto [u0, v0] = smooth_->coordinates(triangle, p);
    const PatchFoot foot = smooth_->closest_on_patch(triangle, x, u0, v0);
    f.closest = smooth_->point(triangle, foot.u, foot.v);
    f.normal = smooth_->normal(triangle, foot.u, foot.v);
    f.distance = std::sqrt(foot.squared_distance);
    f.s = dot(x - f.closest, f.normal) < 0.0 ? -f.distance : f.distance;
    return f;
  }
  const Vec3 an = triangle_area_normal(mesh_, triangle);
  const Vec3 facet = (1.0 / norm(an)) * an;
  f.closest = p;
  f.distance = norm(x - p);
  f.s = dot(x - p, facet) < 0.0 ? -f.distance : f.distance;
  f.normal = surface_normal_ ? surface_normal_(triangle, p) : facet;
  return f;
}

FaceSample MeshFaces::face_query(int face, const Vec3& x) const {
  FaceSample best;
  best.distance = -1.0;
  for (int t : triangles_of_patch_.at(static_cast<std::size_t>(face))) {
    const FaceSample f = sample(t, x);
    if (best.distance < 0.0 || f.distance < best.distance) best = f;
  }
  return best;
}

void MeshFaces::faces_near(const Vec3& x, double reach, std::vector<std::pair<int, FaceSample>>& out) const {
  if (face_count() == 0) return;
  std::vector<int> candidates;
  exact_.triangles_near(x, reach + (smooth_ != nullptr ? smooth_->max_deviation() : 0.0), candidates);
  std::sort(candidates.begin(), candidates.end());  // a fixed order: ties go to the lowest triangle
  const std::size_t first = out.size();
  for (int t : candidates) {
    const int patch = patch_[static_cast<std::size_t>(t)];
    if (patch < 0) continue;
    const FaceSample f = sample(t, x);
    if (f.distance > reach) continue;
    auto it = std::find_if(out.begin() + static_cast<std::ptrdiff_t>(first), out.end(), [&](const auto& e) { return e.first == patch; });
    if (it == out.end())
      out.emplace_back(patch, f);
    else if (f.distance < it->second.distance)
      it->second = f;
  }
}

}  // namespace nlgeo
