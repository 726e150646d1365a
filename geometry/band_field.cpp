#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include <nlgeo/geometry/band_field.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/vdb_band.hpp>

namespace nlgeo {
namespace {

// Lattice coordinate of x when x lies on a band node (to 1e-6 h), else false.
bool lattice_coord(const UniformGrid& grid, const Vec3& x, Coord* c) {
  const double h = grid.spacing;
  for (int k = 0; k < 3; ++k) {
    const auto a = static_cast<std::size_t>(k);
    const double t = (x[a] - grid.origin[a]) / h;
    const double r = std::round(t);
    if (std::abs(t - r) > 1e-6 || !(std::abs(r) < 1e9)) return false;
    (*c)[a] = static_cast<int>(r);
  }
  return true;
}

// Central (one-sided at the rim) difference of s along each axis at band entry a.
Vec3 band_gradient(const DistanceBand& band, std::size_t a) {
  const ActiveSet& act = band.active;
  const Coord c = act.coord(a);
  const double h = act.grid.spacing;
  Vec3 g{0.0, 0.0, 0.0};
  for (int k = 0; k < 3; ++k) {
    Coord lo = c, hi = c;
    --lo[static_cast<std::size_t>(k)];
    ++hi[static_cast<std::size_t>(k)];
    const std::int64_t l = act.find(lo), r = act.find(hi);
    const double s0 = band.s[a];
    double d = 0.0;
    if (l >= 0 && r >= 0)
      d = (band.s[static_cast<std::size_t>(r)] - band.s[static_cast<std::size_t>(l)]) / (2.0 * h);
    else if (r >= 0)
      d = (band.s[static_cast<std::size_t>(r)] - s0) / h;
    else if (l >= 0)
      d = (s0 - band.s[static_cast<std::size_t>(l)]) / h;
    g[static_cast<std::size_t>(k)] = d;
  }
  return g;
}

}  // namespace

BandField::BandField(const DistanceBand& band, const DistanceField* fallback, std::function<Vec3(int, const Vec3&)> surface_normal)
    : band_(&band), fallback_(fallback), surface_normal_(std::move(surface_normal)) {
  if (band.vdb == nullptr) throw ParameterError("BandField needs a band built by build_distance_band (no inside/outside information)");
  if (band.s.size() != band.active.size()) throw ParameterError("BandField: the band's values do not match its nodes");
  far_ = band.vdb->half_width();
  if (band.normal.empty()) {
    normal_.resize(band.active.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, band.active.size(), 4096), [&](const auto& range) {
      for (std::size_t a = range.begin(); a != range.end(); ++a) {
        const Vec3 g = band_gradient(band, a);
        const double len = norm(g);
        normal_[a] = len > 0.0 ? (1.0 / len) * g : Vec3{0.0, 0.0, 0.0};
      }
    });
  }
}

SurfacePoint BandField::query(const Vec3& x) const {
  const ActiveSet& act = band_->active;
  // Band nodes sit at h·ijk; the ActiveSet's grid is offset from that lattice by its origin.
  Coord c{};
  if (!lattice_coord(act.grid, x, &c)) {
    if (fallback_ != nullptr) return fallback_->query(x);
    throw ParameterError("BandField: query point is not a node of the band's lattice (voxel " + std::to_string(voxel()) + ")");
  }
  SurfacePoint q;
  const std::int64_t e = act.find(c);
  if (e < 0) {
    q.s = band_->vdb->inside(x) ? -far_ : far_;
    q.closest = x;
    return q;
  }
  const auto a = static_cast<std::size_t>(e);
  q.s = band_->s[a];
  q.normal = band_->normal.empty() ? normal_[a] : band_->normal[a];
  q.closest = band_->closest.empty() ? x - q.s * q.normal : band_->closest[a];
  if (!band_->triangle.empty()) q.triangle = band_->triangle[a];
  if (surface_normal_ && q.triangle >= 0) {
    const Vec3 n = surface_normal_(q.triangle, q.closest);
    if (norm(n) > 0.0) q.normal = dot(n, q.normal) < 0.0 ? -1.0 * n : n;
  }
  if (!band_->region.empty()) q.region = band_->region[a];
  return q;
}

BoundingBox BandField::aligned_bounds(const BoundingBox& bounds) const {
  const double h = voxel();
  BoundingBox b;
  for (std::size_t k = 0; k < 3; ++k) {
    b.min[k] = (std::floor(bounds.min[k] / h) - 0.5) * h;
    b.max[k] = (std::ceil(bounds.max[k] / h) + 0.5) * h;
  }
  return b;
}

ThinFeature thinnest_feature(const DistanceBand& band, double below, FeatureSide side, std::pair<double, double> z_range) {
  ThinFeature result;
  const ActiveSet& act = band.active;
  const std::size_t n = act.size();
  const double sign = side == FeatureSide::inside ? -1.0 : 1.0;
  for (std::size_t a = 0; a < n; ++a) {
    if (const double z = act.position(a)[2]; z < z_range.first || z >= z_range.second) continue;
    const double depth = sign * band.s[a];
    if (depth > 0.0) ++result.inside_nodes;
    if (!(depth > 0.0) || depth >= below) continue;
    const Coord c = act.coord(a);
    // On the ridge: every neighbour in the band and, along some axis, both neighbours no deeper
    // with their gradients facing apart (more than 120°: the two sides of a wall or a gap, not the
    // 90° of a convex edge). A wall's depth is flat along it, a gap between round bodies widens
    // away from its narrowest: neither needs the node to be deepest along every axis.
    bool in_band = true, crest = false;
    for (int k = 0; k < 3 && in_band; ++k) {
      std::int64_t across[2] = {-1, -1};
      for (int e = 0; e < 2; ++e) {
        Coord nb = c;
        nb[static_cast<std::size_t>(k)] += e == 0 ? -1 : 1;
        across[e] = act.find(nb);
      }
      in_band = across[0] >= 0 && across[1] >= 0;
      if (!in_band || crest) continue;
      const auto lo = static_cast<std::size_t>(across[0]), hi = static_cast<std::size_t>(across[1]);
      if (sign * band.s[lo] > depth || sign * band.s[hi] > depth) continue;
      const Vec3 g0 = band_gradient(band, lo), g1 = band_gradient(band, hi);
      const double n0 = norm(g0), n1 = norm(g1);
      crest = n0 > 0.0 && n1 > 0.0 && dot(g0, g1) < -0.5 * n0 * n1;
    }
    if (!in_band || !crest || norm(band_gradient(band, a)) >= 0.6) continue;
    ++result.nodes;
    if (depth < result.half_thickness) {
      result.half_thickness = depth;
      result.where = act.position(a);
    }
  }
  return result;
}

}  // namespace nlgeo
