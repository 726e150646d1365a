#include <algorithm>
#include <cmath>
#include <deque>
#include <numeric>
#include <unordered_map>

#include <nlgeo/geometry/degenerate_faces.hpp>
#include <nlgeo/geometry/errors.hpp>

namespace nlgeo {
namespace {

/// The three edge lengths of triangle t, opposite corners 2, 0 and 1: |ab|, |bc|, |ca|.
std::array<double, 3> edge_lengths(const TriangleMesh& mesh, const std::array<int, 3>& t) {
  const Vec3& a = mesh.vertices[static_cast<std::size_t>(t[0])];
  const Vec3& b = mesh.vertices[static_cast<std::size_t>(t[1])];
  const Vec3& c = mesh.vertices[static_cast<std::size_t>(t[2])];
  return {norm(b - a), norm(c - b), norm(a - c)};
}

bool repeats_a_vertex(const std::array<int, 3>& t) { return t[0] == t[1] || t[1] == t[2] || t[0] == t[2]; }

bool degenerate(const TriangleMesh& mesh, const std::array<int, 3>& t, double tolerance) {
  if (repeats_a_vertex(t)) return true;
  const std::array<double, 3> e = edge_lengths(mesh, t);
  const double longest = std::max({e[0], e[1], e[2]});
  if (!(longest > 0.0)) return true;
  const Vec3& a = mesh.vertices[static_cast<std::size_t>(t[0])];
  const double twice_area =
      norm(cross(mesh.vertices[static_cast<std::size_t>(t[1])] - a, mesh.vertices[static_cast<std::size_t>(t[2])] - a));
  return twice_area / longest <= tolerance;
}

/// The edge (k, k + 1) of a degenerate face that is shortest: a needle when it is within the
/// tolerance (or a repeated vertex).
int shortest_edge(const TriangleMesh& mesh, const std::array<int, 3>& t) {
  const std::array<double, 3> e = edge_lengths(mesh, t);
  return static_cast<int>(std::min_element(e.begin(), e.end()) - e.begin());
}

int longest_edge(const TriangleMesh& mesh, const std::array<int, 3>& t) {
  const std::array<double, 3> e = edge_lengths(mesh, t);
  return static_cast<int>(std::max_element(e.begin(), e.end()) - e.begin());
}

bool is_needle(const TriangleMesh& mesh, const std::array<int, 3>& t, double tolerance) {
  if (repeats_a_vertex(t)) return true;
  return edge_lengths(mesh, t)[static_cast<std::size_t>(shortest_edge(mesh, t))] <= tolerance;
}

/// Union–find over the vertices; a set is represented by its lowest index.
struct VertexSets {
  std::vector<int> parent;
  explicit VertexSets(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int v) {
    while (parent[static_cast<std::size_t>(v)] != v)
      v = parent[static_cast<std::size_t>(v)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(v)])];
    return v;
  }
  bool join(int a, int b) {
    a = find(a);
    b = find(b);
    if (a == b) return false;
    parent[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);
    return true;
  }
};

/// Collapses every needle's short edge; drops the faces that then repeat a vertex. Returns
/// whether anything changed.
bool collapse_needles(TriangleMesh& mesh, double tolerance, DegenerateFaceLog& log) {
  VertexSets sets(mesh.vertices.size());
  std::int64_t merged = 0;
  for (const auto& t : mesh.triangles) {
    if (repeats_a_vertex(t) || !degenerate(mesh, t, tolerance) || !is_needle(mesh, t, tolerance)) continue;
    const int k = shortest_edge(mesh, t);
    if (sets.join(t[static_cast<std::size_t>(k)], t[static_cast<std::size_t>((k + 1) % 3)])) ++merged;
  }
  log.merged_vertices += merged;
  std::size_t kept = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    std::array<int, 3> tri = mesh.triangles[t];
    for (int& v : tri) v = sets.find(v);
    if (repeats_a_vertex(tri)) {
      ++log.removed_faces;
      continue;
    }
    mesh.triangles[kept] = tri;
    mesh.triangle_region[kept] = mesh.triangle_region[t];
    ++kept;
  }
  const bool changed = kept != mesh.triangles.size();
  mesh.triangles.resize(kept);
  mesh.triangle_region.resize(kept);
  return changed || merged > 0;
}

/// The live faces on each undirected edge, kept up to date while caps are split.
class EdgeFaces {
 public:
  explicit EdgeFaces(const TriangleMesh& mesh) {
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) add(static_cast<int>(t), mesh.triangles[t]);
  }
  void add(int t, const std::array<int, 3>& tri) {
    for (int k = 0; k < 3; ++k) faces_[edge_key(tri[static_cast<std::size_t>(k)], tri[static_cast<std::size_t>((k + 1) % 3)])].push_back(t);
  }
  void remove(int t, const std::array<int, 3>& tri) {
    for (int k = 0; k < 3; ++k)
      std::erase(faces_[edge_key(tri[static_cast<std::size_t>(k)], tri[static_cast<std::size_t>((k + 1) % 3)])], t);
  }
  std::vector<int> on(int a, int b) const {
    const auto it = faces_.find(edge_key(a, b));
    return it == faces_.end() ? std::vector<int>{} : it->second;
  }

 private:
  std::unordered_map<std::uint64_t, std::vector<int>> faces_;
};

/// Splits the faces across each cap's long edge at its far corner and drops the cap. Returns
/// whether anything changed.
bool split_caps(TriangleMesh& mesh, double tolerance, DegenerateFaceLog& log) {
  EdgeFaces edges(mesh);
  std::vector<char> alive(mesh.triangles.size(), 1);
  std::deque<int> caps;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    if (degenerate(mesh, mesh.triangles[t], tolerance)) caps.push_back(static_cast<int>(t));
  const std::size_t budget = 4 * mesh.triangles.size() + 16;  // a split can expose another cap; never loop forever
  std::size_t splits = 0;
  bool changed = false;
  while (!caps.empty() && splits < budget) {
    const int t = caps.front();
    caps.pop_front();
    const std::array<int, 3> cap = mesh.triangles[static_cast<std::size_t>(t)];
    if (!alive[static_cast<std::size_t>(t)] || !degenerate(mesh, cap, tolerance) || is_needle(mesh, cap, tolerance)) continue;
    const int k = longest_edge(mesh, cap);
    const int a = cap[static_cast<std::size_t>(k)], b = cap[static_cast<std::size_t>((k + 1) % 3)],
              c = cap[static_cast<std::size_t>((k + 2) % 3)];
    edges.remove(t, cap);
    alive[static_cast<std::size_t>(t)] = 0;
    ++log.removed_faces;
    changed = true;
    for (const int u : edges.on(a, b)) {
      std::array<int, 3> face = mesh.triangles[static_cast<std::size_t>(u)];
      while (!((face[0] == a || face[0] == b) && (face[1] == a || face[1] == b))) std::rotate(face.begin(), face.begin() + 1, face.end());
      const int p = face[0], q = face[1], d = face[2];
      edges.remove(u, mesh.triangles[static_cast<std::size_t>(u)]);
      if (d == c) {  // the cap's own mirror image: the pair bounds nothing
        alive[static_cast<std::size_t>(u)] = 0;
        ++log.removed_faces;
        continue;
      }
      const std::array<int, 3> first{p, c, d}, second{c, q, d};
      mesh.triangles[static_cast<std::size_t>(u)] = first;
      edges.add(u, first);
      const int added = static_cast<int>(mesh.triangles.size());
      mesh.triangles.push_back(second);
      mesh.triangle_region.push_back(mesh.triangle_region[static_cast<std::size_t>(u)]);
      alive.push_back(1);
      edges.add(added, second);
      ++log.split_faces;
      ++splits;
      for (const int v : {u, added})
        if (degenerate(mesh, mesh.triangles[static_cast<std::size_t>(v)], tolerance)) caps.push_back(v);
    }
  }
  std::size_t kept = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (!alive[t]) continue;
    mesh.triangles[kept] = mesh.triangles[t];
    mesh.triangle_region[kept] = mesh.triangle_region[t];
    ++kept;
  }
  mesh.triangles.resize(kept);
  mesh.triangle_region.resize(kept);
  return changed;
}

/// Drops the vertices no face uses, keeping the others' order.
void remove_unused_vertices(TriangleMesh& mesh) {
  std::vector<int> index(mesh.vertices.size(), -1);
  for (const auto& t : mesh.triangles)
    for (int v : t) index[static_cast<std::size_t>(v)] = 0;
  std::vector<Vec3> kept;
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    if (index[v] < 0) continue;
    index[v] = static_cast<int>(kept.size());
    kept.push_back(mesh.vertices[v]);
  }
  if (kept.size() == mesh.vertices.size()) return;
  for (auto& t : mesh.triangles)
    for (int& v : t) v = index[static_cast<std::size_t>(v)];
  mesh.vertices = std::move(kept);
}

}  // namespace

std::string describe(const DegenerateFaceLog& log) {
  std::string text = "absorbed " + std::to_string(log.degenerate_faces) + (log.degenerate_faces == 1 ? " face" : " faces") +
                     " with no area into the surface (" + std::to_string(log.needles) + " collapsed, " + std::to_string(log.caps) +
                     " caps split into their neighbours)";
  if (!log.where.empty())
    text += ", the first at (" + format_number(log.where[0][0]) + ", " + format_number(log.where[0][1]) + ", " +
            format_number(log.where[0][2]) + ")";
  return text + "; left in, they would open the surface; nlgeo check --repair --save writes the mesh without them";
}

bool is_degenerate_face(const TriangleMesh& mesh, int t, double tolerance) {
  return degenerate(mesh, mesh.triangles[static_cast<std::size_t>(t)], tolerance);
}

double degenerate_face_tolerance(const TriangleMesh& mesh) { return 1e-7 * bounding_box(mesh).diagonal(); }

TriangleMesh absorb_degenerate_faces(const TriangleMesh& mesh, double tolerance, DegenerateFaceLog* log) {
  DegenerateFaceLog local;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (!degenerate(mesh, mesh.triangles[t], tolerance)) continue;
    ++local.degenerate_faces;
    ++(is_needle(mesh, mesh.triangles[t], tolerance) ? local.needles : local.caps);
    if (local.where.size() < 16) local.where.push_back(triangle_centroid(mesh, static_cast<int>(t)));
  }
  TriangleMesh out = mesh;
  if (local.degenerate_faces > 0) {
    constexpr int kRounds = 8;  // a split or a collapse can expose another degenerate face
    for (int round = 0; round < kRounds; ++round) {
      const bool collapsed = collapse_needles(out, tolerance, local);
      const bool split = split_caps(out, tolerance, local);
      if (!collapsed && !split) break;
    }
    remove_unused_vertices(out);
  }
  if (log) *log = local;
  return out;
}

}  // namespace nlgeo
