#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <string>
#include <unordered_map>

#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/mesh_faces.hpp>
#include <nlgeo/geometry/smooth_surface.hpp>

namespace nlgeo {

namespace {

// One patch: p(u, v) = w0 p0 + w1 p1 + w2 p2 + w0 w1 d01 + w1 w2 d12 + w2 w0 d20 with
// (w0, w1, w2) = (1 − u − v, u, v); its second derivatives are constant.
struct Patch {
  Vec3 p0, p1, p2, d01, d12, d20;

  Vec3 at(double u, double v) const {
    const double w0 = 1.0 - u - v;
    return w0 * p0 + u * p1 + v * p2 + (w0 * u) * d01 + (u * v) * d12 + (v * w0) * d20;
  }
  Vec3 du(double u, double v) const { return (p1 - p0) + (1.0 - 2.0 * u - v) * d01 + v * d12 - v * d20; }
  Vec3 dv(double u, double v) const { return (p2 - p0) - u * d01 + u * d12 + (1.0 - u - 2.0 * v) * d20; }
  Vec3 duu() const { return -2.0 * d01; }
  Vec3 dvv() const { return -2.0 * d20; }
  Vec3 duv() const { return d12 - d01 - d20; }
};

Patch patch_of(const TriangleMesh& mesh, const std::array<Vec3, 3>& bump, int t) {
  const auto& tri = mesh.triangles[static_cast<std::size_t>(t)];
  return {mesh.vertices[static_cast<std::size_t>(tri[0])],
          mesh.vertices[static_cast<std::size_t>(tri[1])],
          mesh.vertices[static_cast<std::size_t>(tri[2])],
          bump[0],
          bump[1],
          bump[2]};
}

// Newton's method for min |q(s) − x|² on the edge curve q(s) = a + s e + s(1 − s) d, s ∈ [0, 1].
double closest_on_edge(const Vec3& a, const Vec3& e, const Vec3& d, const Vec3& x, double& best_d2) {
  double s = std::clamp(dot(x - a, e) / std::max(dot(e, e), 1e-300), 0.0, 1.0);
  for (int it = 0; it < 12; ++it) {
    const Vec3 r = a + s * e + (s * (1.0 - s)) * d - x;
    const Vec3 q1 = e + (1.0 - 2.0 * s) * d;
    const double g = dot(r, q1);
    double hess = dot(q1, q1) - 2.0 * dot(r, d);
    if (!(hess > 0.0)) hess = dot(q1, q1);
    const double next = std::clamp(s - g / hess, 0.0, 1.0);
    const bool done = std::abs(next - s) < 1e-14;
    s = next;
    if (done) break;
  }
  best_d2 = squared_norm(a + s * e + (s * (1.0 - s)) * d - x);
  return s;
}

// The bump d of a smooth edge e = p_b − p_a with vertex normals n_a, n_b: half of Phong
// tessellation's, d = −½[(e·n_a) n_a − (e·n_b) n_b], so that with exact normals the edge curve is
// within O(h⁴) of a circle; an end that does not resolve the edge's bend adds none. (Nagata's
// bump, whose end tangents are perpendicular to the normals, was measured too: 4x closer on the
// ball with its exact normals, but 2x farther on the ellipsoid and the torus with fitted ones,
// whose errors it divides by the small angle between the normals.)
Vec3 smooth_bump(const Vec3& e, const Vec3& na, const Vec3& nb, bool a_resolves, bool b_resolves) {
  return -0.5 * ((a_resolves ? dot(e, na) * na : Vec3{0.0, 0.0, 0.0}) - (b_resolves ? dot(e, nb) * nb : Vec3{0.0, 0.0, 0.0}));
}

// Max's weights: the vertex normal that is exact for vertices on a sphere (N. Max, 1999).
Vec3 max_weight(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ea = a - p, eb = b - p;
  const double w = squared_norm(ea) * squared_norm(eb);
  return w > 0.0 ? (1.0 / w) * cross(ea, eb) : Vec3{0.0, 0.0, 0.0};
}

// The tangent of a crease curve at p from its neighbours a and b on the curve: the derivative of
// the quadratic through a, p, b (second order on uneven spacing).
Vec3 crease_tangent(const Vec3& a, const Vec3& p, const Vec3& b) {
  const double la = norm(p - a), lb = norm(b - p);
  return normalized((la * la) * (b - p) + (lb * lb) * (p - a));
}

// A height function z = a x² + b xy + c y² + d x + e y over the tangent plane of a first normal n0
// at p, fitted by least squares to the neighbours q (weights 1/|q − p|², so the nearest count most):
// its normal is second-order accurate on any mesh, where vertex-normal averages are first order
// unless the mesh is symmetric about each vertex. Mean and Gaussian curvature from its second
// derivatives, positive where the surface is convex.
struct QuadricFit {
  Vec3 normal{0.0, 0.0, 0.0};
  double mean = 0.0, gaussian = 0.0;
  bool ok = false;         // the fit exists: its curvature is used
  bool normal_ok = false;  // and its normal lies in the facets' cone: the edges bend by it
};

QuadricFit fit_quadric(const Vec3& p, const Vec3& n0, const std::vector<Vec3>& neighbours) {
  QuadricFit fit;
  if (neighbours.size() < 6) return fit;
  const Vec3 helper = std::abs(n0[0]) < 0.6 ? Vec3{1.0, 0.0, 0.0} : Vec3{0.0, 1.0, 0.0};
  const Vec3 t1 = normalized(cross(n0, helper)), t2 = cross(n0, t1);
  Eigen::MatrixXd A(static_cast<Eigen::Index>(neighbours.size()), 5);
  Eigen::VectorXd z(static_cast<Eigen::Index>(neighbours.size()));
  double scale = 0.0;
  for (const Vec3& q : neighbours) scale = std::max(scale, norm(q - p));
  if (!(scale > 0.0)) return fit;
  for (std::size_t i = 0; i < neighbours.size(); ++i) {
    const Vec3 r = (1.0 / scale) * (neighbours[i] - p);  // unit-sized coordinates: a well-scaled system
    const double x = dot(r, t1), y = dot(r, t2), w = 1.0 / std::max(dot(r, r), 1e-12);
    const auto row = static_cast<Eigen::Index>(i);
    A.row(row) << w * x * x, w * x * y, w * y * y, w * x, w * y;
    z(row) = w * dot(r, n0);
  }
  if (z.cwiseAbs().maxCoeff() <= 1e-12) {  // a planar neighbourhood: n0 is its normal, exactly
    fit.normal = n0;
    fit.ok = true;
    return fit;
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  const Eigen::VectorXd r = qr.matrixR().diagonal().cwiseAbs();
  if (r.minCoeff() <= 1e-6 * r.maxCoeff()) return fit;  // neighbours that do not pin a quadric
  const Eigen::VectorXd c = qr.solve(z);
  const double hx = c(3), hy = c(4), hxx = 2.0 * c(0) / scale, hxy = c(1) / scale, hyy = 2.0 * c(2) / scale;
  const double g = 1.0 + hx * hx + hy * hy;
  fit.normal = normalized(n0 - hx * t1 - hy * t2);
  fit.mean = -((1.0 + hy * hy) * hxx - 2.0 * hx * hy * hxy + (1.0 + hx * hx) * hyy) / (2.0 * std::pow(g, 1.5));
  fit.gaussian = (hxx * hyy - hxy * hxy) / (g * g);
  fit.ok = std::isfinite(fit.mean) && std::isfinite(fit.gaussian) && dot(fit.normal, n0) > 0.5;
  return fit;
}

// True when unit normal n lies in the cone of the facet normals around a vertex, widened to twice
// its spread about its centre (seen in the tangent plane of n0): a fitted normal may extrapolate a
// little beyond the facets at a patch's rim, but not tilt where every facet agrees, as along the
// straight rulings of a CAD fillet, whose long edges would otherwise bend by length × tilt.
bool within_facet_cone(const Vec3& n, const Vec3& n0, const std::vector<Vec3>& facets) {
  using P2 = std::array<double, 2>;
  const Vec3 helper = std::abs(n0[0]) < 0.6 ? Vec3{1.0, 0.0, 0.0} : Vec3{0.0, 1.0, 0.0};
  const Vec3 t1 = normalized(cross(n0, helper)), t2 = cross(n0, t1);
  std::vector<P2> q;
  P2 c{0.0, 0.0};
  for (const Vec3& f : facets) {
    q.push_back({dot(f, t1), dot(f, t2)});
    c = {c[0] + q.back()[0] / static_cast<double>(facets.size()), c[1] + q.back()[1] / static_cast<double>(facets.size())};
  }
  for (P2& p : q) p = {c[0] + 2.0 * (p[0] - c[0]), c[1] + 2.0 * (p[1] - c[1])};
  std::sort(q.begin(), q.end());
  const auto turn = [](const P2& o, const P2& a, const P2& b) { return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]); };
  std::vector<P2> hull;  // Andrew's monotone chain, counter-clockwise
  for (int pass = 0; pass < 2; ++pass) {
    const std::size_t start = hull.size();
    for (const P2& p : q) {
      while (hull.size() >= start + 2 && turn(hull[hull.size() - 2], hull.back(), p) <= 0.0) hull.pop_back();
      hull.push_back(p);
    }
    hull.pop_back();
    std::reverse(q.begin(), q.end());
  }
  const P2 x{dot(n, t1), dot(n, t2)};
  constexpr double kTolerance = 1e-9;
  const auto segment_distance = [&](const P2& a, const P2& b) {
    const double lx = b[0] - a[0], ly = b[1] - a[1], l2 = lx * lx + ly * ly;
    const double t = l2 > 0.0 ? std::clamp(((x[0] - a[0]) * lx + (x[1] - a[1]) * ly) / l2, 0.0, 1.0) : 0.0;
    return std::hypot(x[0] - a[0] - t * lx, x[1] - a[1] - t * ly);
  };
  if (hull.size() >= 3) {
    bool inside = true;
    for (std::size_t i = 0; i < hull.size(); ++i) inside = inside && turn(hull[i], hull[(i + 1) % hull.size()], x) >= 0.0;
    if (inside) return true;
  }
  double nearest = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < hull.size(); ++i) nearest = std::min(nearest, segment_distance(hull[i], hull[(i + 1) % hull.size()]));
  if (hull.empty() && !q.empty()) nearest = segment_distance(q[0], q[0]);
  return nearest <= kTolerance;
}

// The mesh's edges and the normals and tangents their bumps are made of.
struct EdgeBumps {
  const TriangleMesh& mesh;
  std::vector<int> patch;
  std::unordered_map<std::uint64_t, std::vector<int>> users;  // edge → its triangles
  std::unordered_map<std::uint64_t, Vec3> normal_sum;         // (vertex, patch) → Σ Max weights
  std::unordered_map<std::uint64_t, QuadricFit> fitted;       // (vertex, patch) → the quadric fit
  std::unordered_map<int, std::vector<int>> crease_neighbours;
  std::unordered_map<std::uint64_t, Vec3> bump;  // edge → d (symmetric in its two vertices)
  std::vector<std::vector<int>> triangles_of;    // vertex → its triangles (in patches)
  std::vector<std::array<int, 3>> sector;        // per corner: its vertex's sector (lowest triangle)
  std::vector<Vec3> facet;                       // unit facet normals, computed once
  double smooth_cos = 1.0;

  int vertex(int t, int k) const { return mesh.triangles[static_cast<std::size_t>(t)][static_cast<std::size_t>(k % 3)]; }
  Vec3 position(int v) const { return mesh.vertices[static_cast<std::size_t>(v)]; }
  // A vertex has one normal per sector: per fan of its triangles joined across smooth edges, so a
  // crease that ends inside a patch (a dart) keeps its two sides apart, as smoothing groups do.
  std::uint64_t corner_key(int v, int t) const {
    int k = 0;
    while (vertex(t, k) != v) ++k;
    return (static_cast<std::uint64_t>(v) << 32) |
           static_cast<std::uint64_t>(sector[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)]);
  }
  // Numbers each vertex's sectors by their lowest triangle.
  void find_sectors() {
    sector.assign(mesh.triangles.size(), {-1, -1, -1});
    std::vector<int> parent;
    for (int v = 0; v < static_cast<int>(mesh.vertices.size()); ++v) {
      const std::vector<int>& fan = triangles_of[static_cast<std::size_t>(v)];
      parent.resize(fan.size());
      for (std::size_t i = 0; i < fan.size(); ++i) parent[i] = static_cast<int>(i);
      const auto root = [&](int i) {
        while (parent[static_cast<std::size_t>(i)] != i)
          i = parent[static_cast<std::size_t>(i)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(i)])];
        return i;
      };
      for (std::size_t i = 0; i < fan.size(); ++i) {
        for (int k = 0; k < 3; ++k) {
          if (vertex(fan[i], k) != v) continue;
          for (int w : {vertex(fan[i], k + 1), vertex(fan[i], k + 2)}) {
            const std::vector<int>& tris = users.at(edge_key(v, w));
            if (!is_smooth(tris)) continue;
            const int other = tris[0] == fan[i] ? tris[1] : tris[0];
            const auto j = static_cast<int>(std::find(fan.begin(), fan.end(), other) - fan.begin());
            parent[static_cast<std::size_t>(root(static_cast<int>(i)))] = root(j);
          }
        }
      }
      std::vector<int> lowest(fan.size(), std::numeric_limits<int>::max());
      for (std::size_t i = 0; i < fan.size(); ++i)
        lowest[static_cast<std::size_t>(root(static_cast<int>(i)))] =
            std::min(lowest[static_cast<std::size_t>(root(static_cast<int>(i)))], fan[i]);
      for (std::size_t i = 0; i < fan.size(); ++i)
        for (int k = 0; k < 3; ++k)
          if (vertex(fan[i], k) == v)
            sector[static_cast<std::size_t>(fan[i])][static_cast<std::size_t>(k)] =
                lowest[static_cast<std::size_t>(root(static_cast<int>(i)))];
    }
  }
  // Smooth: two triangles of one patch that bend less than the crease angle.
  bool is_smooth(const std::vector<int>& tris) const {
    if (tris.size() != 2) return false;
    const int a = tris[0], b = tris[1];
    return patch[static_cast<std::size_t>(a)] == patch[static_cast<std::size_t>(b)] &&
           dot(facet[static_cast<std::size_t>(a)], facet[static_cast<std::size_t>(b)]) >= smooth_cos;
  }
  // True when the neighbourhood of vertex a resolves the bend of its edge to b (in t's patch): the
  // edge that continues it backwards beyond a (the most nearly opposite one, within 60°) is at
  // most 3 times shorter. A long ruling of a CAD fillet ends among the short edges of a corner
  // blend, whose averaged normal tilts; bending the ruling by that tilt would bulge it by its
  // length times the tilt. Unresolved, that end adds no bend.
  bool resolves(int a, int b, int t) const {
    const Vec3 pa = position(a), u = normalized(position(b) - pa);
    double best = 0.5, back = 0.0;
    for (int s : triangles_of[static_cast<std::size_t>(a)]) {
      if (patch[static_cast<std::size_t>(s)] != patch[static_cast<std::size_t>(t)]) continue;
      for (int k = 0; k < 3; ++k) {
        const int w = vertex(s, k);
        if (w == a || w == b) continue;
        const double c = -dot(normalized(position(w) - pa), u);
        if (c > best) best = c, back = norm(position(w) - pa);
      }
    }
    return back == 0.0 || norm(position(b) - pa) <= 3.0 * back;
  }
  // The crease curve's tangent at v for its edge along `chord`. No bend (the chord itself) at a
  // corner, where the crease turns by more than the crease angle, and for the longer of two edges
  // more than 3 times apart in length: one circle through the three points would then bend a
  // straight CAD edge by its length times the turn into the arc beside it.
  Vec3 tangent_at(int v, const Vec3& chord) const {
    const auto it = crease_neighbours.find(v);
    if (it == crease_neighbours.end() || it->second.size() != 2) return normalized(chord);
    std::vector<int> nb = it->second;
    std::sort(nb.begin(), nb.end());
    const Vec3 a = position(nb[0]), p = position(v), b = position(nb[1]);
    if (dot(normalized(p - a), normalized(b - p)) < smooth_cos) return normalized(chord);
    const double la = norm(p - a), lb = norm(b - p), l = norm(chord);
    if (std::max(la, lb) > 3.0 * std::min(la, lb) && l >= 0.999 * std::max(la, lb)) return normalized(chord);
    return crease_tangent(a, p, b);
  }

  EdgeBumps(const TriangleMesh& m, double crease_degrees) : mesh(m), smooth_cos(std::cos(crease_degrees * std::numbers::pi / 180.0)) {
    crease_patches(mesh, crease_degrees, patch);
    facet.resize(mesh.triangles.size());
    for (std::size_t t = 0; t < facet.size(); ++t) facet[t] = normalized(triangle_area_normal(mesh, static_cast<int>(t)));
    triangles_of.resize(mesh.vertices.size());
    for (int t = 0; t < static_cast<int>(mesh.triangles.size()); ++t)
      if (patch[static_cast<std::size_t>(t)] >= 0)
        for (int k = 0; k < 3; ++k) triangles_of[static_cast<std::size_t>(vertex(t, k))].push_back(t);
    users = edge_triangles(mesh, [&](int t) { return patch[static_cast<std::size_t>(t)] >= 0; });
    find_sectors();
    for (int t = 0; t < static_cast<int>(mesh.triangles.size()); ++t) {  // in triangle order: deterministic sums
      if (patch[static_cast<std::size_t>(t)] < 0) continue;
      for (int k = 0; k < 3; ++k) {
        Vec3& n = normal_sum[corner_key(vertex(t, k), t)];
        n = n + max_weight(position(vertex(t, k)), position(vertex(t, k + 1)), position(vertex(t, k + 2)));
      }
    }
    fit_vertices();
    for (const auto& [key, tris] : users) {
      if (is_smooth(tris)) continue;
      const int a = static_cast<int>(key >> 32), b = static_cast<int>(key & 0xffffffffu);
      crease_neighbours[a].push_back(b);
      crease_neighbours[b].push_back(a);
    }
    for (const auto& [key, tris] : users) {
      const int t = tris[0];
      int k = 0;
      while (edge_key(vertex(t, k), vertex(t, k + 1)) != key) ++k;
      const int a = vertex(t, k), b = vertex(t, k + 1);
      const Vec3 e = position(b) - position(a);
      Vec3 d;
      if (is_smooth(tris)) {
        d = smooth_bump(e, vertex_normal(a, t), vertex_normal(b, t), resolves(a, b, t), resolves(b, a, t));
      } else {
        const Vec3 ta = tangent_at(a, e), tb = tangent_at(b, e);
        d = 0.5 * (dot(e, ta) * ta - dot(e, tb) * tb);
      }
      bump[key] = d;
    }
  }
  // The normal of vertex v in t's patch: the quadric fit's, or Max's where the fit is not possible.
  Vec3 vertex_normal(int v, int t) const {
    const auto it = fitted.find(corner_key(v, t));
    return it != fitted.end() && it->second.normal_ok ? it->second.normal : normalized(normal_sum.at(corner_key(v, t)));
  }
  // Fits each (vertex, sector) to the vertices of the triangles two smooth edges from its sector.
  void fit_vertices() {
    std::vector<int> ring, reached, frontier, next;
    std::vector<Vec3> points, facets;
    for (const auto& [key, sum] : normal_sum) {
      const int v = static_cast<int>(key >> 32);
      reached.clear();
      for (int t : triangles_of[static_cast<std::size_t>(v)])
        if (corner_key(v, t) == key) reached.push_back(t);
      const std::vector<int> own = reached;
      frontier = reached;
      for (int depth = 0; depth < 2; ++depth) {
        next.clear();
        for (int t : frontier)
          for (int k = 0; k < 3; ++k) {
            const std::vector<int>& tris = users.at(edge_key(vertex(t, k), vertex(t, k + 1)));
            if (!is_smooth(tris)) continue;
            const int other = tris[0] == t ? tris[1] : tris[0];
            if (std::find(reached.begin(), reached.end(), other) == reached.end()) reached.push_back(other), next.push_back(other);
          }
        frontier.swap(next);
      }
      ring.clear();
      for (int t : reached)
        for (int k = 0; k < 3; ++k) ring.push_back(vertex(t, k));
      std::sort(ring.begin(), ring.end());
      ring.erase(std::unique(ring.begin(), ring.end()), ring.end());
      points.clear();
      for (int w : ring)
        if (w != v) points.push_back(position(w));
      QuadricFit fit = fit_quadric(position(v), normalized(sum), points);
      facets.clear();
      for (int t : own) facets.push_back(facet[static_cast<std::size_t>(t)]);
      fit.normal_ok = fit.ok && within_facet_cone(fit.normal, normalized(sum), facets);
      fitted[key] = fit;
    }
  }
  std::array<Vec3, 3> of_triangle(int t) const {
    if (patch[static_cast<std::size_t>(t)] < 0) return {Vec3{0.0, 0.0, 0.0}, Vec3{0.0, 0.0, 0.0}, Vec3{0.0, 0.0, 0.0}};
    return {bump.at(edge_key(vertex(t, 0), vertex(t, 1))), bump.at(edge_key(vertex(t, 1), vertex(t, 2))),
            bump.at(edge_key(vertex(t, 2), vertex(t, 0)))};
  }
};

// True when the patch of t turns against its flat triangle somewhere (a mesh too coarse for its
// bends): its normal, sampled at the corners, edge midpoints and centre, leaves the facet's half space.
bool folds(const TriangleMesh& mesh, const std::array<Vec3, 3>& bump, int t) {
  const Patch P = patch_of(mesh, bump, t);
  const Vec3 facet = normalized(triangle_area_normal(mesh, t));
  static constexpr double kSamples[7][2] = {{0, 0}, {1, 0}, {0, 1}, {0.5, 0}, {0.5, 0.5}, {0, 0.5}, {1.0 / 3, 1.0 / 3}};
  for (const auto& uv : kSamples)
    if (dot(normalized(cross(P.du(uv[0], uv[1]), P.dv(uv[0], uv[1]))), facet) < 0.25) return true;
  return false;
}

}  // namespace

SmoothSurface::SmoothSurface(const TriangleMesh& mesh, const ExactDistance& exact, double crease_degrees) : mesh_(mesh), exact_(exact) {
  if (!(crease_degrees > 0.0 && crease_degrees <= 180.0))
    throw ParameterError("crease angle must be in (0, 180] degrees, got " + std::to_string(crease_degrees));
  EdgeBumps edges(mesh, crease_degrees);
  for (const auto& [key, tris] : edges.users) crease_edges_ += edges.is_smooth(tris) ? 0 : 1;
  const int count = static_cast<int>(mesh.triangles.size());
  // Patches that fold straighten their edges (both neighbours see the same straight edge); repeat
  // until none folds: a flat triangle never does, so this ends.
  for (bool changed = true; changed;) {
    changed = false;
    for (int t = 0; t < count; ++t) {
      if (edges.patch[static_cast<std::size_t>(t)] < 0 || !folds(mesh, edges.of_triangle(t), t)) continue;
      for (int k = 0; k < 3; ++k) edges.bump[edge_key(edges.vertex(t, k), edges.vertex(t, k + 1))] = Vec3{0.0, 0.0, 0.0};
      ++straightened_;
      changed = true;
    }
  }
  // For the sign at feet on edges and corners: the triangle across each edge, the vertex normals.
  neighbour_.assign(static_cast<std::size_t>(count), {-1, -1, -1});
  corner_normal_.assign(static_cast<std::size_t>(count), {Vec3{0.0, 0.0, 0.0}, Vec3{0.0, 0.0, 0.0}, Vec3{0.0, 0.0, 0.0}});
  std::vector<Vec3> vertex_sum(mesh.vertices.size(), Vec3{0.0, 0.0, 0.0});
  for (int t = 0; t < count; ++t)
    for (int k = 0; k < 3; ++k)
      vertex_sum[static_cast<std::size_t>(edges.vertex(t, k))] =
          vertex_sum[static_cast<std::size_t>(edges.vertex(t, k))] +
          max_weight(edges.position(edges.vertex(t, k)), edges.position(edges.vertex(t, k + 1)), edges.position(edges.vertex(t, k + 2)));
  for (int t = 0; t < count; ++t) {
    for (int k = 0; k < 3; ++k) {
      corner_normal_[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)] =
          normalized(vertex_sum[static_cast<std::size_t>(edges.vertex(t, k))]);
      const auto it = edges.users.find(edge_key(edges.vertex(t, k), edges.vertex(t, k + 1)));
      if (it == edges.users.end() || it->second.size() != 2) continue;
      neighbour_[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)] = it->second[0] == t ? it->second[1] : it->second[0];
    }
  }
  corner_curvature_.assign(static_cast<std::size_t>(count), {SurfaceCurvature{}, SurfaceCurvature{}, SurfaceCurvature{}});
  for (int t = 0; t < count; ++t) {
    if (edges.patch[static_cast<std::size_t>(t)] < 0) continue;
    for (int k = 0; k < 3; ++k) {
      const auto it = edges.fitted.find(edges.corner_key(edges.vertex(t, k), t));
      if (it != edges.fitted.end() && it->second.ok)
        corner_curvature_[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)] = {it->second.mean, it->second.gaussian};
    }
  }
  bump_.resize(static_cast<std::size_t>(count));
  deviation_.assign(static_cast<std::size_t>(count), 0.0);
  for (int t = 0; t < count; ++t) {
    bump_[static_cast<std::size_t>(t)] = edges.of_triangle(t);
    for (const Vec3& d : bump_[static_cast<std::size_t>(t)]) deviation_[static_cast<std::size_t>(t)] += 0.25 * norm(d);
    max_deviation_ = std::max(max_deviation_, deviation_[static_cast<std::size_t>(t)]);
  }
}

PatchFoot SmoothSurface::closest_on_patch(int t, const Vec3& x, double u, double v) const {
  const Patch P = patch_of(mesh_, bump_[static_cast<std::size_t>(t)], t);
  // Newton's method inside the triangle; a step that leaves it ends on its boundary, where the
  // minimum is then sought on the three edge curves.
  bool interior = false;
  for (int it = 0; it < 16; ++it) {
    const Vec3 r = P.at(u, v) - x, pu = P.du(u, v), pv = P.dv(u, v);
    const double gu = dot(pu, r), gv = dot(pv, r);
    double huu = dot(pu, pu) + dot(r, P.duu()), huv = dot(pu, pv) + dot(r, P.duv()), hvv = dot(pv, pv) + dot(r, P.dvv());
    if (!(huu > 0.0 && huu * hvv - huv * huv > 1e-12 * huu * hvv)) {  // Gauss–Newton where the Hessian is not definite
      huu = dot(pu, pu), huv = dot(pu, pv), hvv = dot(pv, pv);
    }
    const double det = huu * hvv - huv * huv;
    if (!(det > 0.0)) break;
    const double su = -(hvv * gu - huv * gv) / det, sv = -(huu * gv - huv * gu) / det;
    double alpha = 1.0;
    if (u + su < 0.0) alpha = std::min(alpha, -u / su);
    if (v + sv < 0.0) alpha = std::min(alpha, -v / sv);
    if (u + v + su + sv > 1.0) alpha = std::min(alpha, (1.0 - u - v) / (su + sv));
    u = std::max(0.0, u + alpha * su);
    v = std::max(0.0, v + alpha * sv);
    if (alpha < 1.0) break;
    if (su * su + sv * sv < 1e-24) {
      interior = true;
      break;
    }
  }
  const bool inside = u > 0.0 && v > 0.0 && u + v < 1.0;
  PatchFoot foot{.triangle = t, .u = u, .v = v, .squared_distance = squared_norm(P.at(u, v) - x), .feature = inside ? 0 : 1};
  if (interior && inside) return foot;
  const Vec3 corner[3] = {P.p0, P.p1, P.p2};
  const Vec3 bump[3] = {P.d01, P.d12, P.d20};
  for (int k = 0; k < 3; ++k) {
    double d2 = 0.0;
    const double s = closest_on_edge(corner[k], corner[(k + 1) % 3] - corner[k], bump[k], x, d2);
    if (d2 >= foot.squared_distance) continue;
    // (u, v) of the point s along edge k: (s, 0), (1 − s, s), (0, 1 − s).
    const double eu = k == 0 ? s : k == 1 ? 1.0 - s : 0.0, ev = k == 0 ? 0.0 : k == 1 ? s : 1.0 - s;
    foot = {.triangle = t, .u = eu, .v = ev, .squared_distance = d2, .feature = (s > 0.0 && s < 1.0) ? 1 : 2};
  }
  return foot;
}

SurfacePoint SmoothSurface::project(const Vec3& x, int flat_triangle, const Vec3& flat_closest, bool flat_inside) const {
  const auto [u0, v0] = coordinates(flat_triangle, flat_closest);
  PatchFoot best = closest_on_patch(flat_triangle, x, u0, v0);
  // Other patches can be nearer only where their flat triangle is within the best distance plus
  // their deviation; visited in triangle order, so ties are decided the same way every time.
  std::vector<int> candidates;
  exact_.triangles_near(x, std::sqrt(best.squared_distance) + max_deviation_, candidates);
  std::sort(candidates.begin(), candidates.end());
  for (int t : candidates) {
    if (t == flat_triangle) continue;
    const auto& tri = mesh_.triangles[static_cast<std::size_t>(t)];
    Vec3 p;
    const double flat_d2 = point_triangle_squared_distance(x, mesh_.vertices[static_cast<std::size_t>(tri[0])],
                                                           mesh_.vertices[static_cast<std::size_t>(tri[1])],
                                                           mesh_.vertices[static_cast<std::size_t>(tri[2])], &p);
    const double lower = std::sqrt(flat_d2) - deviation_[static_cast<std::size_t>(t)];
    if (lower > 0.0 && lower * lower >= best.squared_distance) continue;
    const auto [u, v] = coordinates(t, p);
    const PatchFoot foot = closest_on_patch(t, x, u, v);
    if (foot.squared_distance < best.squared_distance) best = foot;
  }
  SurfacePoint q;
  q.triangle = best.triangle;
  q.closest = point(best.triangle, best.u, best.v);
  q.region = mesh_.triangle_region.empty() ? 0 : mesh_.triangle_region[static_cast<std::size_t>(best.triangle)];
  const Vec3 n = normal(best.triangle, best.u, best.v);
  const double distance = std::sqrt(best.squared_distance);
  // The sign: the polyhedron's, except within twice the deviation of the surface, where x may lie
  // between the flat and the curved surface; there a foot inside a patch decides by its normal.
  bool inside = flat_inside;
  if (distance <= 2.0 * max_deviation_) inside = dot(x - q.closest, pseudo_normal(best, q.closest)) < 0.0;
  q.s = inside ? -distance : distance;
  if (best.feature == 0 || distance <= 1e-12 * (1.0 + norm(x)))
    q.normal = n;
  else
    q.normal = (inside ? -1.0 / distance : 1.0 / distance) * (x - q.closest);
  return q;
}

Vec3 SmoothSurface::pseudo_normal(const PatchFoot& foot, const Vec3& p) const {
  const auto t = static_cast<std::size_t>(foot.triangle);
  if (foot.feature == 0) return normal(foot.triangle, foot.u, foot.v);
  const double w0 = 1.0 - foot.u - foot.v;
  if (foot.feature == 2) return corner_normal_[t][foot.u > 0.5 ? 1 : foot.v > 0.5 ? 2 : (w0 > 0.5 ? 0 : 0)];
  // An edge: the normals of the two patches that meet there, summed.
  const int k = foot.v <= 0.0 ? 0 : w0 <= 1e-15 ? 1 : 2;
  const Vec3 n = normal(foot.triangle, foot.u, foot.v);
  const int other = neighbour_[t][static_cast<std::size_t>(k)];
  if (other < 0) return n;
  const auto [u, v] = coordinates(other, p);
  return n + normal(other, u, v);
}

SurfacePoint SmoothSurface::query(const Vec3& x) const {
  const SurfacePoint flat = exact_.query(x);
  if (flat.triangle < 0) return flat;
  return project(x, flat.triangle, flat.closest, flat.s < 0.0);
}

Vec3 SmoothSurface::point(int t, double u, double v) const { return patch_of(mesh_, bump_.at(static_cast<std::size_t>(t)), t).at(u, v); }

Vec3 SmoothSurface::normal(int t, double u, double v) const {
  const Patch P = patch_of(mesh_, bump_.at(static_cast<std::size_t>(t)), t);
  const Vec3 n = cross(P.du(u, v), P.dv(u, v));
  return norm(n) > 0.0 ? normalized(n) : normalized(triangle_area_normal(mesh_, t));
}

SurfaceCurvature SmoothSurface::curvature(int t, double u, double v) const {
  // The quadric fits' curvatures interpolated: second order on any mesh, where the patches' own
  // second derivatives are first order (measured in `nlgeo verify surface`).
  const auto& c = corner_curvature_.at(static_cast<std::size_t>(t));
  const double w0 = 1.0 - u - v;
  return {w0 * c[0].mean + u * c[1].mean + v * c[2].mean, w0 * c[0].gaussian + u * c[1].gaussian + v * c[2].gaussian};
}

namespace {

// Radon's 7-point rule on the triangle (0,0), (1,0), (0,1): exact to degree 5; weights sum to 1/2.
template <class F>
double radon7(const F& f) {
  const double r = std::sqrt(15.0), a = (6.0 - r) / 21.0, b = (6.0 + r) / 21.0;
  const double wa = (155.0 - r) / 2400.0, wb = (155.0 + r) / 2400.0;
  return (9.0 / 80.0) * f(1.0 / 3.0, 1.0 / 3.0) + wa * (f(a, a) + f(1.0 - 2.0 * a, a) + f(a, 1.0 - 2.0 * a)) +
         wb * (f(b, b) + f(1.0 - 2.0 * b, b) + f(b, 1.0 - 2.0 * b));
}

}  // namespace

double SmoothSurface::area() const {
  double sum = 0.0;
  for (int t = 0; t < static_cast<int>(bump_.size()); ++t) {
    const Patch P = patch_of(mesh_, bump_[static_cast<std::size_t>(t)], t);
    sum += radon7([&](double u, double v) { return norm(cross(P.du(u, v), P.dv(u, v))); });
  }
  return sum;
}

double SmoothSurface::volume() const {
  double sum = 0.0;  // (1/3) ∫ p·n dA
  for (int t = 0; t < static_cast<int>(bump_.size()); ++t) {
    const Patch P = patch_of(mesh_, bump_[static_cast<std::size_t>(t)], t);
    sum += radon7([&](double u, double v) { return dot(P.at(u, v), cross(P.du(u, v), P.dv(u, v))); });
  }
  return sum / 3.0;
}

std::array<double, 2> SmoothSurface::coordinates(int t, const Vec3& p) const {
  const auto& tri = mesh_.triangles.at(static_cast<std::size_t>(t));
  const Vec3 a = mesh_.vertices[static_cast<std::size_t>(tri[0])];
  const Vec3 e1 = mesh_.vertices[static_cast<std::size_t>(tri[1])] - a, e2 = mesh_.vertices[static_cast<std::size_t>(tri[2])] - a;
  const Vec3 r = p - a;
  const double d11 = dot(e1, e1), d12 = dot(e1, e2), d22 = dot(e2, e2), r1 = dot(r, e1), r2 = dot(r, e2);
  const double det = d11 * d22 - d12 * d12;
  if (!(det > 0.0)) return {0.0, 0.0};
  double u = std::max(0.0, (d22 * r1 - d12 * r2) / det), v = std::max(0.0, (d11 * r2 - d12 * r1) / det);
  if (u + v > 1.0) {
    const double sum = u + v;
    u /= sum;
    v /= sum;
  }
  return {u, v};
}

void project_band(const SmoothSurface& surface, const TriangleMesh& mesh, DistanceBand& band) {
  if (band.triangle.size() != band.s.size() || band.closest.size() != band.s.size())
    throw ParameterError("project_band needs a band with closest points and triangles (the exact backend)");
  const bool regions = band.region.size() == band.s.size() && !mesh.triangle_region.empty();
  const bool normals = band.normal.size() == band.s.size();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, band.s.size(), 512), [&](const tbb::blocked_range<std::size_t>& range) {
    for (std::size_t i = range.begin(); i < range.end(); ++i) {
      if (band.triangle[i] < 0) continue;
      const Vec3 x = band.active.position(i);
      const SurfacePoint q = surface.project(x, band.triangle[i], band.closest[i], band.s[i] < 0.0);
      band.s[i] = q.s;
      band.closest[i] = q.closest;
      band.triangle[i] = q.triangle;
      if (normals) band.normal[i] = q.normal;
      if (regions) band.region[i] = q.region;
    }
  });
}

}  // namespace nlgeo
