#include "nonlocal/consistent_layer.hpp"

#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>

#include "nonlocal/problem.hpp"

namespace nlgeo {

namespace {

// Two faces whose normals are closer than this (|n_e · n_f| above it) cannot be told apart by
// an affine u: nearly parallel faces, or the opposite walls of a part thinner than the horizon.
constexpr double kParallel = 0.9;
// A face joins a row's affine model only when its normal is at least this far (the sine of the
// angle) out of the span of the faces already in it: sin 25.8°, the same angle as kParallel.
constexpr double kIndependent = 0.4359;

// The faces of point a's list that the affine model keeps, nearest first, each well out of the
// span of the nearer ones (at most three); false when two face opposite ways (a wall thinner
// than the horizon), where no affine u has both faces' data.
bool independent_faces(const NearFaces& faces, std::size_t a, std::vector<std::size_t>& kept) {
  kept.clear();
  std::vector<std::size_t> order;
  for (auto e = static_cast<std::size_t>(faces.begin[a]); e < static_cast<std::size_t>(faces.begin[a + 1]); ++e) order.push_back(e);
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
    return faces.sample[x].distance < faces.sample[y].distance || (faces.sample[x].distance == faces.sample[y].distance && x < y);
  });
  std::array<Vec3, 3> basis{};  // orthonormal basis of the kept normals' span
  for (std::size_t e : order) {
    const Vec3& n = faces.sample[e].normal;
    for (std::size_t k : kept)
      if (dot(n, faces.sample[k].normal) < -kParallel) return false;
    if (kept.size() == 3) continue;
    Vec3 r = n;  // what of n the kept normals do not span: |r| = sin of its angle to their span
    for (std::size_t k = 0; k < kept.size(); ++k) r = r - dot(r, basis[k]) * basis[k];
    const double len = norm(r);
    if (len < kIndependent) continue;
    basis[kept.size()] = (1.0 / len) * r;
    kept.push_back(e);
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
      field.faces_near(nodes.position(a), reach, found[a]);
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

double lost_flux(const System& sys, std::size_t a, const std::vector<double>& v,
                 const std::function<double(const Coord&, const Vec3&)>& outside, const std::function<double(std::size_t)>& across) {
  const UniformGrid& grid = sys.points.nodes.grid;
  const double cell = grid.cell_volume();
  const double ka = sys.kappa[a], ca = sys.layer_scale[a];
  const Coord c = sys.points.nodes.coord(a);
  double lost = 0.0;
  for (const StencilOffset& o : sys.stencil.offsets) {
    const Coord cj{c[0] + o.offset[0], c[1] + o.offset[1], c[2] + o.offset[2]};
    const std::int64_t j = sys.points.nodes.find_near(cj, a);
    if (j >= 0 && sys.cut(a, static_cast<std::size_t>(j))) {
      lost += 2.0 * o.weight * ((across ? across(static_cast<std::size_t>(j)) : outside(cj, grid.position(cj))) - v[a]);
    } else if (j >= 0) {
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

namespace {

// λ per list entry for faces with smooth extensions: the flux of s_f the row loses.
std::vector<double> lost_of_extensions(const System& sys, const DistanceField& field, const NearFaces& faces, double reach) {
  const std::size_t n = sys.size();
  const double near = reach + sys.spec.horizon + sys.points.nodes.grid.spacing;
  std::vector<double> lambda(faces.face.size(), 0.0);
  std::vector<double> sf(n);
  for (int f = 0; f < field.face_count(); ++f) {
    if (std::find(faces.face.begin(), faces.face.end(), f) == faces.face.end()) continue;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
      for (std::size_t a = range.begin(); a != range.end(); ++a)
        sf[a] = std::abs(sys.s[a]) <= near ? field.face_query(f, sys.points.nodes.position(a)).s : 0.0;
    });
    const auto outside = [&](const Coord&, const Vec3& x) { return field.face_query(f, x).s; };
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
      for (std::size_t a = range.begin(); a != range.end(); ++a)
        for (auto e = static_cast<std::size_t>(faces.begin[a]); e < static_cast<std::size_t>(faces.begin[a + 1]); ++e)
          if (faces.face[e] == f && !sys.fixed[a]) lambda[e] = lost_flux(sys, a, sf, outside);
    });
  }
  return lambda;
}

// λ per list entry for mesh patches, which have no extension beyond their creases: the flux of
// the tangent plane at the foot point, n_f · m_i with m_i the lost flux of the coordinates. Only
// rows near two or more independent patches need it; the others keep the layer of s.
std::vector<double> lost_of_tangent_planes(const System& sys, const NearFaces& faces) {
  const std::size_t n = sys.size();
  std::array<std::vector<double>, 3> coordinate;
  for (std::size_t k = 0; k < 3; ++k) {
    coordinate[k].resize(n);
    for (std::size_t a = 0; a < n; ++a) coordinate[k][a] = sys.points.nodes.position(a)[k];
  }
  std::vector<double> lambda(faces.face.size(), 0.0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
    std::vector<std::size_t> kept;
    for (std::size_t a = range.begin(); a != range.end(); ++a) {
      if (faces.count(a) < 2 || sys.fixed[a] || !independent_faces(faces, a, kept) || kept.size() < 2) continue;
      Vec3 m{0.0, 0.0, 0.0};
      for (std::size_t k = 0; k < 3; ++k) m[k] = lost_flux(sys, a, coordinate[k], [k](const Coord&, const Vec3& x) { return x[k]; });
      for (auto e = static_cast<std::size_t>(faces.begin[a]); e < static_cast<std::size_t>(faces.begin[a + 1]); ++e)
        lambda[e] = dot(faces.sample[e].normal, m);
    }
  });
  return lambda;
}

}  // namespace

void split_layer_by_face(System& sys, const DistanceField& field, const NearFaces& faces, double reach) {
  if (faces.empty()) return;
  const std::size_t n = sys.size();
  const bool extensions = field.face_extensions();
  const std::vector<double> lambda = extensions ? lost_of_extensions(sys, field, faces, reach) : lost_of_tangent_planes(sys, faces);
  // ζ = (N Nᵀ)⁻¹ λ over each row's independent faces; the nearest face stays on the point.
  std::vector<std::size_t> kept;
  for (std::size_t a = 0; a < n; ++a) {
    if (faces.count(a) == 0 || sys.fixed[a]) continue;
    if (!independent_faces(faces, a, kept)) continue;  // a thin wall: the point keeps the layer of s
    if (!extensions && kept.size() < 2) continue;      // one patch: the layer of s has its curvature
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
