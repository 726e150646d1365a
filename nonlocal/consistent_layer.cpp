#include "nonlocal/consistent_layer.hpp"

#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "nonlocal/problem.hpp"

namespace nlgeo {

namespace {

// Two faces whose normals are closer than this (|n_e · n_f| above it) cannot be told apart by
// an affine u: nearly parallel faces, or the opposite walls of a part thinner than the horizon.
constexpr double kParallel = 0.9;

// The faces of point a's list that the affine model keeps, nearest first; false when two of them
// face opposite ways (a wall thinner than the horizon), where no affine u has both faces' data.
bool independent_faces(const NearFaces& faces, std::size_t a, std::vector<std::size_t>& kept) {
  kept.clear();
  std::vector<std::size_t> order;
  for (auto e = static_cast<std::size_t>(faces.begin[a]); e < static_cast<std::size_t>(faces.begin[a + 1]); ++e) order.push_back(e);
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
    return faces.sample[x].distance < faces.sample[y].distance || (faces.sample[x].distance == faces.sample[y].distance && x < y);
  });
  for (std::size_t e : order) {
    bool separate = true;
    for (std::size_t k : kept) {
      const double c = dot(faces.sample[e].normal, faces.sample[k].normal);
      if (c < -kParallel) return false;
      separate = separate && c <= kParallel;
    }
    if (separate) kept.push_back(e);
  }
  return true;
}

}  // namespace

NearFaces near_faces(const DistanceField& field, const ActiveSet& nodes, const std::vector<double>& s, double reach) {
  NearFaces out;
  const int count = field.face_count();
  const std::size_t n = nodes.size();
  out.begin.assign(n + 1, 0);
  if (count == 0) return out;
  std::vector<std::vector<std::pair<int, FaceSample>>> found(n);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
    for (std::size_t a = range.begin(); a != range.end(); ++a) {
      if (std::abs(s[a]) > reach) continue;
      const Vec3 x = nodes.position(a);
      for (int f = 0; f < count; ++f) {
        const FaceSample q = field.face_query(f, x);
        if (q.distance <= reach) found[a].emplace_back(f, q);
      }
    }
  });
  for (std::size_t a = 0; a < n; ++a) {
    out.begin[a + 1] = out.begin[a] + static_cast<std::int64_t>(found[a].size());
    for (const auto& [f, q] : found[a]) {
      out.face.push_back(f);
      out.sample.push_back(q);
    }
  }
  return out;
}

int tangent_basis(const NearFaces& faces, std::size_t a, double radius, const Vec3& fallback, int dimension, Vec3 out[3]) {
  std::array<Vec3, 3> normal{};
  int rank = 0;
  auto add = [&](Vec3 v) {  // Gram–Schmidt; directions already spanned are skipped
    for (int k = 0; k < rank; ++k) v = v - dot(v, normal[static_cast<std::size_t>(k)]) * normal[static_cast<std::size_t>(k)];
    const double len = norm(v);
    if (len > 0.3 && rank < dimension) normal[static_cast<std::size_t>(rank++)] = (1.0 / len) * v;
  };
  if (!faces.empty())
    for (auto e = static_cast<std::size_t>(faces.begin[a]); e < static_cast<std::size_t>(faces.begin[a + 1]); ++e)
      if (faces.sample[e].distance <= radius) add(faces.sample[e].normal);
  if (rank == 0) add(fallback);
  int m = 0;
  for (int axis = 0; axis < dimension && m < dimension - rank; ++axis) {
    Vec3 v{0.0, 0.0, 0.0};
    v[axis] = 1.0;
    for (int k = 0; k < rank; ++k) v = v - dot(v, normal[static_cast<std::size_t>(k)]) * normal[static_cast<std::size_t>(k)];
    for (int k = 0; k < m; ++k) v = v - dot(v, out[k]) * out[k];
    const double len = norm(v);
    if (len > 0.3) out[m++] = (1.0 / len) * v;
  }
  return m;
}

double lost_flux(const System& sys, std::size_t a, const std::vector<double>& v, const std::function<double(const Coord&, const Vec3&)>& outside) {
  const UniformGrid& grid = sys.points.nodes.grid;
  const double cell = grid.cell_volume();
  const double ka = sys.kappa[a], ca = sys.layer_scale[a];
  const Coord c = sys.points.nodes.coord(a);
  double lost = 0.0;
  for (const StencilOffset& o : sys.stencil.offsets) {
    const Coord cj{c[0] + o.offset[0], c[1] + o.offset[1], c[2] + o.offset[2]};
    const std::int64_t j = sys.points.nodes.find(cj);
    if (j >= 0) {
      const auto b = static_cast<std::size_t>(j);
      const double kb = sys.kappa[b];
      const double kept = (ka * ca + kb * sys.layer_scale[b]) * (sys.points.volume[b] / cell);
      if (kept == ka + kb) continue;
      lost += (ka + kb - kept) / (0.5 * (ka + kb)) * o.weight * (v[b] - v[a]);
    } else {
      const Vec3 xj = grid.position(cj);
      lost += 2.0 * o.weight * (outside(cj, xj) - v[a]);
    }
  }
  return lost;
}

std::vector<std::uint8_t> point_locations(const System& sys, const NearFaces& faces, double radius) {
  std::vector<std::uint8_t> out(sys.size(), 0);
  for (std::size_t a = 0; a < sys.size(); ++a) {
    if (faces.empty()) {
      out[a] = std::abs(sys.s[a]) < radius ? 1 : 0;
      continue;
    }
    int near = 0;
    for (auto e = static_cast<std::size_t>(faces.begin[a]); e < static_cast<std::size_t>(faces.begin[a + 1]); ++e)
      near += faces.sample[e].distance <= radius ? 1 : 0;
    out[a] = static_cast<std::uint8_t>(std::min(near, 3));
  }
  return out;
}

void split_layer_by_face(System& sys, const DistanceField& field, const NearFaces& faces, double reach) {
  if (faces.empty()) return;
  const std::size_t n = sys.size();
  const UniformGrid& grid = sys.points.nodes.grid;
  // λ per list entry: the flux of s_f the row loses.
  std::vector<double> lambda(faces.face.size(), 0.0);
  std::vector<double> sf(n);
  for (int f = 0; f < field.face_count(); ++f) {
    bool used = false;
    for (int g : faces.face) used = used || g == f;
    if (!used) continue;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
      for (std::size_t a = range.begin(); a != range.end(); ++a)
        sf[a] = std::abs(sys.s[a]) <= reach + sys.spec.horizon + grid.spacing ? field.face_query(f, sys.points.nodes.position(a)).s : 0.0;
    });
    const auto outside = [&](const Coord&, const Vec3& x) { return field.face_query(f, x).s; };
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
      for (std::size_t a = range.begin(); a != range.end(); ++a)
        for (auto e = static_cast<std::size_t>(faces.begin[a]); e < static_cast<std::size_t>(faces.begin[a + 1]); ++e)
          if (faces.face[e] == f && !sys.fixed[a]) lambda[e] = lost_flux(sys, a, sf, outside);
    });
  }
  // ζ = (N Nᵀ)⁻¹ λ over each row's independent faces; the nearest face stays on the point.
  std::vector<std::size_t> kept;
  for (std::size_t a = 0; a < n; ++a) {
    if (faces.count(a) == 0 || sys.fixed[a]) continue;
    if (!independent_faces(faces, a, kept)) continue;  // a thin wall: the point keeps the layer of s
    const auto k = static_cast<Eigen::Index>(kept.size());
    Eigen::MatrixXd gram(k, k);
    Eigen::VectorXd lam(k);
    for (Eigen::Index p = 0; p < k; ++p) {
      lam[p] = lambda[kept[static_cast<std::size_t>(p)]];
      for (Eigen::Index q = 0; q < k; ++q)
        gram(p, q) = dot(faces.sample[kept[static_cast<std::size_t>(p)]].normal, faces.sample[kept[static_cast<std::size_t>(q)]].normal);
    }
    const Eigen::VectorXd zeta = gram.ldlt().solve(lam);
    for (Eigen::Index p = 0; p < k; ++p) {
      const FaceSample& q = faces.sample[kept[static_cast<std::size_t>(p)]];
      if (p == 0) {
        sys.layer[a] = zeta[p];
        sys.closest[a] = q.closest;
        sys.normal[a] = q.normal;
        sys.region[a] = q.region;
        continue;
      }
      if (zeta[p] == 0.0) continue;
      FaceTerm t;
      t.point = a;
      t.layer = zeta[p];
      t.closest = q.closest;
      t.normal = q.normal;
      t.region = q.region;
      t.depth = -q.s;
      sys.face_terms.push_back(t);
    }
  }
}

}  // namespace nlgeo
