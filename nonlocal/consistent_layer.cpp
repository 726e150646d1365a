#include <tbb/parallel_for.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>

#include <nlgeo/nonlocal/consistent_layer.hpp>
#include <nlgeo/nonlocal/problem.hpp>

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

namespace {

/// Every neighbour row a loses flux to, with the weight its difference v_j − v_a takes in the
/// lost flux: 2 w for a missing or cut one (`j` −1 for a node that is no point), (κ_a + κ_j −
/// ψ_aj V_j/h^d)/κ̄ w for a point kept with less than the full grid's coefficient.
template <class Visit>
void for_each_lost(const System& sys, std::size_t a, Visit&& visit) {
  const UniformGrid& grid = sys.points.nodes.grid;
  const double cell = grid.cell_volume();
  const double ka = sys.kappa[a], ca = sys.layer_scale[a];
  const Coord c = sys.points.nodes.coord(a);
  for (const StencilOffset& o : sys.stencil.offsets) {
    const Coord cj{c[0] + o.offset[0], c[1] + o.offset[1], c[2] + o.offset[2]};
    const std::int64_t j = sys.points.nodes.find_near(cj, a);
    if (j < 0) {
      visit(cj, std::int64_t{-1}, false, 2.0 * o.weight);
      continue;
    }
    const auto b = static_cast<std::size_t>(j);
    if (sys.cut(a, b)) {
      visit(cj, j, true, 2.0 * o.weight);
      continue;
    }
    const double kb = sys.kappa[b];
    const double kept = (ka * ca + kb * sys.layer_scale[b]) * (sys.points.volume[b] / cell);
    if (kept != ka + kb) visit(cj, j, false, (ka + kb - kept) / (0.5 * (ka + kb)) * o.weight);
  }
}

}  // namespace

double lost_flux(const System& sys, std::size_t a, const std::vector<double>& v,
                 const std::function<double(const Coord&, const Vec3&)>& outside, const std::function<double(std::size_t)>& across) {
  const UniformGrid& grid = sys.points.nodes.grid;
  double lost = 0.0;
  for_each_lost(sys, a, [&](const Coord& cj, std::int64_t j, bool cut, double weight) {
    double value = 0.0;
    if (j < 0)
      value = outside(cj, grid.position(cj));
    else if (cut)
      value = across ? across(static_cast<std::size_t>(j)) : outside(cj, grid.position(cj));
    else
      value = v[static_cast<std::size_t>(j)];
    lost += weight * (value - v[a]);
  });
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

namespace {

// The faces within the horizon that are not nearly parallel to a nearer one.
std::size_t distinct_faces_within(const NearFaces& faces, std::size_t a, double horizon) {
  std::vector<Vec3> seen;
  for (auto e = static_cast<std::size_t>(faces.begin[a]); e < static_cast<std::size_t>(faces.begin[a + 1]); ++e) {
    if (faces.sample[e].distance > horizon) continue;
    bool known = false;
    for (const Vec3& n : seen) known = known || dot(n, faces.sample[e].normal) > kParallel;
    if (!known) seen.push_back(faces.sample[e].normal);
  }
  return seen.size();
}

// Whether two faces within the horizon face opposite ways (a wall thinner than it).
bool faces_oppose_within(const NearFaces& faces, std::size_t a, double horizon) {
  for (auto e = static_cast<std::size_t>(faces.begin[a]); e < static_cast<std::size_t>(faces.begin[a + 1]); ++e)
    for (auto f = e + 1; f < static_cast<std::size_t>(faces.begin[a + 1]); ++f)
      if (faces.sample[e].distance <= horizon && faces.sample[f].distance <= horizon &&
          dot(faces.sample[e].normal, faces.sample[f].normal) < -kParallel)
        return true;
  return false;
}

// Whether the affine model of the row holds: every face within the horizon is one of its kept
// faces or nearly parallel to one. Where faces surround the row (a limb, a claw, a cone's tip,
// faceted more finely than the horizon) the kept three span every direction but miss the others'
// data and most of the flux the row loses: measured at a claw tip, Σ ζ_f 11–27 against the
// layer of s 75–134.
bool affine_model_holds(const NearFaces& faces, std::size_t a, const std::vector<std::size_t>& kept, double horizon) {
  for (auto e = static_cast<std::size_t>(faces.begin[a]); e < static_cast<std::size_t>(faces.begin[a + 1]); ++e) {
    if (faces.sample[e].distance > horizon) continue;
    bool represented = false;
    for (std::size_t k : kept) represented = represented || dot(faces.sample[e].normal, faces.sample[k].normal) > kParallel;
    if (!represented) return false;
  }
  return true;
}

// Where no affine u fits the faces (a wall thinner than the horizon, a limb, a tip), the data of
// each face carry two parts: what a linear u explains, g_f = b · n_f for the least-squares
// gradient b of the faces' data, and the rest r_f = g_f − b · n_f (a flux out of both sides of a
// wall, out of all round a limb, which no linear u has). The row loses b · m of the first (m the
// lost flux of the coordinates: exact for any linear u) and Σ_f ζ^s_f r_f of the second, ζ^s_f
// the flux of s it loses beyond face f up to the medial surface: each missing neighbour belongs
// to the face it lies beyond (the one whose tangent plane at the row's foot it is farthest
// outside) and counts s_j − s_f(x_a), from the row's own distance to that face, instead of s read
// from the nearest face across the medial surface. Both are linear in g: ζ = ζ^s + P (m − Nᵀ ζ^s)
// with P = Ω N (Nᵀ Ω N)⁺, Ω the faces' shares |ζ^s_f|, unless that turns a weight negative (then
// ζ^s alone). A kept neighbour (a cut cell, a scaled row) counts for the nearest face, as in the
// layer of s. Nearly parallel faces are one.
// Returns false (the point keeps the layer of s) with fewer than two faces.
/// One side of Γ a row loses flux through: its outward normal, the row's foot on it, the row's
/// signed distance to it (s_f(x_a) ≤ 0) and the region whose data it reads.
struct Side {
  Vec3 normal{0.0, 0.0, 0.0}, closest{0.0, 0.0, 0.0};
  double s = 0.0;
  int region = 0;
};

/// The weights ζ_f ≥ 0 closest to the shares ζ^s (in the metric of 1/|ζ^s_f|) with Σ_f ζ_f n_f =
/// m, the row's loss of every linear u: the least-squares correction ζ = ζ^s + Ω N (Nᵀ Ω N)⁺ (m −
/// Nᵀ ζ^s) over the sides still free, a side whose weight comes out negative fixed at 0 and the
/// rest solved again (a negative weight would make a Robin row's diagonal indefinite). Empty when
/// the shares themselves are not positive.
Eigen::VectorXd consistent_weights(const std::vector<Side>& sides, const std::vector<double>& shares, const Vec3& m) {
  const auto count = static_cast<Eigen::Index>(sides.size());
  Eigen::VectorXd share(count), omega(count);
  double total = 0.0;
  for (Eigen::Index g = 0; g < count; ++g) {
    share[g] = shares[static_cast<std::size_t>(g)];
    total += std::abs(share[g]);
  }
  if (share.minCoeff() < 0.0 || !(total > 0.0)) return {};
  for (Eigen::Index g = 0; g < count; ++g) omega[g] = share[g] + 1e-12 * total;
  std::vector<char> free(sides.size(), 1);
  Eigen::VectorXd layer = share;
  for (Eigen::Index round = 0; round < count; ++round) {
    Eigen::Matrix3d gram = Eigen::Matrix3d::Zero();
    Eigen::Vector3d unexplained(m[0], m[1], m[2]);
    for (Eigen::Index g = 0; g < count; ++g) {
      if (!free[static_cast<std::size_t>(g)]) continue;
      const Eigen::Vector3d n(sides[static_cast<std::size_t>(g)].normal[0], sides[static_cast<std::size_t>(g)].normal[1],
                              sides[static_cast<std::size_t>(g)].normal[2]);
      gram += omega[g] * n * n.transpose();
      unexplained -= share[g] * n;
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(gram);
    Eigen::Vector3d inverse = Eigen::Vector3d::Zero();
    for (Eigen::Index k = 0; k < 3; ++k)
      if (eig.eigenvalues()[k] > 1e-6 * eig.eigenvalues().maxCoeff()) inverse[k] = 1.0 / eig.eigenvalues()[k];
    const Eigen::Vector3d dual = eig.eigenvectors() * inverse.asDiagonal() * eig.eigenvectors().transpose() * unexplained;
    Eigen::Index worst = -1;
    for (Eigen::Index g = 0; g < count; ++g) {
      if (!free[static_cast<std::size_t>(g)]) {
        layer[g] = 0.0;
        continue;
      }
      const Eigen::Vector3d n(sides[static_cast<std::size_t>(g)].normal[0], sides[static_cast<std::size_t>(g)].normal[1],
                              sides[static_cast<std::size_t>(g)].normal[2]);
      layer[g] = share[g] + omega[g] * n.dot(dual);
      if (layer[g] < 0.0 && (worst < 0 || layer[g] < layer[worst])) worst = g;
    }
    if (worst < 0) return layer;
    free[static_cast<std::size_t>(worst)] = 0;
  }
  return {};
}

/// The layer of row a split over `sides` (side 0 its nearest), `beyond(x_j, cut)` naming the side
/// each missing or cut neighbour lies beyond (see split_at_the_medial_surface). Writes the row's
/// layer and face terms; returns false, writing nothing, when a weight would be negative.
bool layer_per_side(System& sys, std::size_t a, const std::vector<Side>& sides, const std::function<std::size_t(const Vec3&, bool)>& beyond,
                    const std::function<double(std::size_t, const Coord&, const Vec3&)>& outside, std::vector<FaceTerm>& terms) {
  const UniformGrid& grid = sys.points.nodes.grid;
  const Vec3 xa = sys.points.nodes.position(a);
  std::vector<double> zeta(sides.size(), 0.0);
  Vec3 m{0.0, 0.0, 0.0};  // the lost flux of the coordinates
  for_each_lost(sys, a, [&](const Coord& cj, std::int64_t j, bool cut, double weight) {
    const Vec3 xj = j >= 0 ? sys.points.nodes.position(static_cast<std::size_t>(j)) : grid.position(cj);
    for (std::size_t k = 0; k < 3; ++k) m[k] += weight * (xj[k] - xa[k]);
    if (j >= 0 && !cut) {
      zeta[0] += weight * (sys.s[static_cast<std::size_t>(j)] - sys.s[a]);
      return;
    }
    const std::size_t f = beyond(xj, cut);
    const Side& q = sides[f];
    const double sj = cut ? q.s + dot(q.normal, xj - xa) : outside(a, cj, xj);  // a cut point: beyond the side's plane
    zeta[f] += weight * (sj - q.s);
  });
  const Eigen::VectorXd layer = consistent_weights(sides, zeta, m);
  if (layer.size() == 0) return false;
  for (std::size_t g = 0; g < sides.size(); ++g) {
    const Side& q = sides[g];
    const double z = layer[static_cast<Eigen::Index>(g)];
    if (g == 0) {
      sys.layer[a] = z;
      sys.closest[a] = q.closest;
      sys.normal[a] = q.normal;
      sys.region[a] = q.region;
      continue;
    }
    if (z == 0.0) continue;
    terms.push_back({.point = a, .layer = z, .closest = q.closest, .normal = q.normal, .region = q.region, .depth = -q.s});
  }
  return true;
}

bool split_at_the_medial_surface(System& sys, const NearFaces& faces, std::size_t a, double horizon,
                                 const std::function<double(std::size_t, const Coord&, const Vec3&)>& outside,
                                 std::vector<FaceTerm>& terms) {
  std::vector<std::size_t> order;
  for (auto e = static_cast<std::size_t>(faces.begin[a]); e < static_cast<std::size_t>(faces.begin[a + 1]); ++e)
    if (faces.sample[e].distance <= horizon) order.push_back(e);
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
    return faces.sample[x].distance < faces.sample[y].distance || (faces.sample[x].distance == faces.sample[y].distance && x < y);
  });
  std::vector<Side> sides;  // one per distinct face within the horizon, nearest first
  for (std::size_t e : order) {
    const FaceSample& q = faces.sample[e];
    bool known = false;
    for (const Side& side : sides) known = known || dot(q.normal, side.normal) > kParallel;
    if (!known) sides.push_back({.normal = q.normal, .closest = q.closest, .s = q.s, .region = q.region});
  }
  if (sides.size() < 2) return false;
  // The side a neighbour lies beyond: the one whose tangent plane at the row's foot it is farthest outside.
  const auto beyond = [&](const Vec3& xj, bool) {
    std::size_t best = 0;
    double farthest = -HUGE_VAL;
    for (std::size_t g = 0; g < sides.size(); ++g)
      if (const double out = dot(sides[g].normal, xj - sides[g].closest); out > farthest) {
        farthest = out;
        best = g;
      }
    return best;
  };
  return layer_per_side(sys, a, sides, beyond, outside, terms);
}

}  // namespace

bool split_layer_by_side(System& sys, const DistanceField& field, std::size_t a,
                         const std::function<double(std::size_t, const Coord&, const Vec3&)>& outside, std::vector<FaceTerm>& terms) {
  if (sys.fixed[a] || sys.layer[a] == 0.0) return false;
  const UniformGrid& grid = sys.points.nodes.grid;
  const double behind = 0.5 * sys.spec.horizon;
  const Vec3 pa = sys.closest[a], na = sys.normal[a];
  // Cheap first: a missing neighbour well behind the row's own tangent plane is outside Ω on
  // another side of a part thinner than the horizon.
  std::vector<std::pair<std::int64_t, Vec3>> missing;
  bool thin = false;
  for_each_lost(sys, a, [&](const Coord& cj, std::int64_t j, bool, double) {
    if (j >= 0) return;
    const Vec3 xj = grid.position(cj);
    missing.emplace_back(grid.linear_index(cj), xj);
    thin = thin || dot(na, xj - pa) < -behind;
  });
  if (!thin) return false;
  const Vec3 xa = sys.points.nodes.position(a);
  std::vector<Side> sides{{.normal = na, .closest = pa, .s = sys.s[a], .region = sys.region[a]}};
  std::vector<std::pair<std::int64_t, std::size_t>> side_of;  // missing node → its side, sorted by node
  constexpr std::size_t kMaxSides = 8;
  for (const auto& [node, xj] : missing) {
    const SurfacePoint q = field.query(xj);
    std::size_t f = sides.size();
    for (std::size_t g = 0; g < sides.size() && f == sides.size(); ++g)
      if (dot(q.normal, sides[g].normal) > kParallel) f = g;
    if (f == sides.size()) {
      if (sides.size() == kMaxSides || !(norm(q.normal) > 0.5)) {
        f = 0;
      } else {
        const double sa = std::min(0.0, dot(q.normal, xa - q.closest));  // the row's distance to that side's plane
        sides.push_back({.normal = q.normal, .closest = xa - sa * q.normal, .s = sa, .region = q.region});
      }
    }
    side_of.emplace_back(node, f);
  }
  if (sides.size() < 2) return false;
  std::sort(side_of.begin(), side_of.end());
  const auto beyond = [&](const Vec3& xj, bool cut) -> std::size_t {
    if (cut) return 0;
    Coord c{};
    for (std::size_t k = 0; k < 3; ++k) c[k] = static_cast<int>(std::lround((xj[k] - grid.origin[k]) / grid.spacing));
    const auto it = std::lower_bound(side_of.begin(), side_of.end(), std::pair{grid.linear_index(c), std::size_t{0}});
    return it != side_of.end() && it->first == grid.linear_index(c) ? it->second : 0;
  };
  return layer_per_side(sys, a, sides, beyond, outside, terms);
}

namespace {

// Row a's split layer: over its sides where it sits in a thin part, over its independent faces
// where the affine model holds (ζ = (N Nᵀ)⁻¹ λ), else the layer of s. The nearest face stays on
// the point; the others' shares go to `terms`.
void split_row(System& sys, const DistanceField& field, const NearFaces& faces, const std::vector<double>& lambda, std::size_t a,
               const std::function<double(std::size_t, const Coord&, const Vec3&)>& outside, std::vector<FaceTerm>& terms) {
  const double horizon = sys.spec.horizon * (1.0 + 1e-12);
  std::vector<std::size_t> kept;
  const bool independent = independent_faces(faces, a, kept);
  if ((faces_oppose_within(faces, a, horizon) || (independent && !affine_model_holds(faces, a, kept, horizon))) &&
      split_at_the_medial_surface(sys, faces, a, horizon, outside, terms))
    return;  // a thin part: one layer per face, up to the medial surface
  if (distinct_faces_within(faces, a, horizon) < 2 && split_layer_by_side(sys, field, a, outside, terms)) return;  // a thin smooth part
  if (!independent) return;                                 // faces opposite: the point keeps the layer of s
  if (!field.face_extensions() && kept.size() < 2) return;  // one patch: the layer of s has its curvature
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
    } else if (zeta[p] != 0.0) {
      terms.push_back({.point = a, .layer = zeta[p], .closest = q.closest, .normal = q.normal, .region = q.region, .depth = -q.s});
    }
  }
}

}  // namespace

void for_each_row_with_terms(System& sys, const std::function<void(std::size_t, std::vector<FaceTerm>&)>& row) {
  constexpr std::size_t kBlock = 1024;  // fixed blocks, joined in order: face terms stay in point order
  const std::size_t n = sys.size(), blocks = (n + kBlock - 1) / kBlock;
  std::vector<std::vector<FaceTerm>> terms(blocks);
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
    for (std::size_t a = b * kBlock; a < std::min(n, (b + 1) * kBlock); ++a) row(a, terms[b]);
  });
  for (const auto& block : terms) sys.face_terms.insert(sys.face_terms.end(), block.begin(), block.end());
}

void split_layer_by_face(System& sys, const DistanceField& field, const NearFaces& faces, double reach,
                         const std::function<double(std::size_t, const Coord&, const Vec3&)>& outside) {
  if (faces.empty()) return;
  const std::vector<double> lambda =
      field.face_extensions() ? lost_of_extensions(sys, field, faces, reach) : lost_of_tangent_planes(sys, faces);
  for_each_row_with_terms(sys, [&](std::size_t a, std::vector<FaceTerm>& terms) {
    if (faces.count(a) > 0 && !sys.fixed[a]) split_row(sys, field, faces, lambda, a, outside, terms);
  });
}

}  // namespace nlgeo
