#include "apps/domain_checks.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <sstream>

namespace nlgeo::app {
namespace {

/// Whether the expression's value at x is acceptable; never throws.
bool acceptable(const VolumeData& d, const Vec3& x, double t) {
  try {
    const double v = (*d.compiled)({x[0], x[1], x[2], t});
    return !d.positive || v > 0.0;
  } catch (const Error&) {
    return false;  // not finite
  }
}

std::string text_of(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

/// The SceneError for expression `d` at x (a point inside the domain; `constant`: anywhere).
[[noreturn]] void fail(const VolumeData& d, const Vec3& x, double t, bool constant = false) {
  std::string value;
  bool finite = true;
  try {
    value = "is " + text_of((*d.compiled)({x[0], x[1], x[2], t}));
  } catch (const Error&) {
    value = "is not finite (NaN or infinity)";
    finite = false;
  }
  const std::string where = constant ? std::string(" (a constant)")
                                     : " at (" + text_of(x[0]) + ", " + text_of(x[1]) + ", " + text_of(x[2]) + "), t = " + text_of(t) +
                                           ", a point inside the domain";
  const std::string need = !finite ? "it must be finite everywhere in the domain; check its sqrt, log and divisions there"
                                   : "it must be positive everywhere in the domain; check its sign there";
  throw SceneError(d.scene->where + ": " + d.scene->key + ": '" + d.scene->text + "' " + value + where + "; " + need);
}

/// The values of x, y, z, nx, ny, nz, t (and u = 0) in the order `e` takes them.
std::vector<double> surface_values(const Expression& e, const Vec3& x, const Vec3& n, double t) {
  std::vector<double> v{x[0], x[1], x[2], n[0], n[1], n[2], t};
  v.resize(e.variables().size(), 0.0);
  return v;
}

bool acceptable_on_boundary(const BoundaryData& d, const Vec3& x, const Vec3& n, double t) {
  try {
    (void)(*d.compiled)(surface_values(*d.compiled, x, n, t));
    return true;
  } catch (const Error&) {
    return false;
  }
}

/// Where a boundary datum is evaluated at node x, or false when it is not evaluated there.
bool evaluation_point(const BoundaryData& d, const SurfacePoint& q, const Vec3& x, double h, double delta,
                      const std::vector<const SceneBoundary*>& entry_of, Vec3& at) {
  const std::size_t region = static_cast<std::size_t>(std::max(0, q.region));
  if (!entry_of.empty() && (region >= entry_of.size() || entry_of[region] != d.entry)) return false;
  if (d.collar) {
    at = x;
    return q.s > 0.0 && q.s <= delta;
  }
  at = q.closest;
  return std::abs(q.s) <= h;
}

}  // namespace

void check_on_boundary(const std::vector<BoundaryData>& data, const DistanceField& field, const UniformGrid& grid, double delta,
                       const std::vector<const SceneBoundary*>& entry_of, double t) {
  std::vector<const BoundaryData*> varying;
  for (const BoundaryData& d : data)
    if (d.compiled != nullptr && !d.compiled->uses("u") && !d.compiled->is_constant()) varying.push_back(&d);
  if (varying.empty()) return;
  constexpr std::int64_t none = std::numeric_limits<std::int64_t>::max();
  std::atomic<std::int64_t> first{none};
  const double h = grid.spacing;
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, grid.node_count(), 4096), [&](const auto& range) {
    for (std::int64_t i = range.begin(); i != range.end() && i < first.load(std::memory_order_relaxed); ++i) {
      const Vec3 x = grid.position(grid.coord(i));
      const SurfacePoint q = field.query(x);
      if (q.s < -h || q.s > delta) continue;
      for (const BoundaryData* d : varying) {
        Vec3 at{};
        if (!evaluation_point(*d, q, x, h, delta, entry_of, at) || acceptable_on_boundary(*d, at, q.normal, t)) continue;
        std::int64_t seen = first.load();
        while (i < seen && !first.compare_exchange_weak(seen, i)) {}
        break;
      }
    }
  });
  if (first.load() == none) return;
  const Vec3 x = grid.position(grid.coord(first.load()));
  const SurfacePoint q = field.query(x);
  for (const BoundaryData* d : varying) {
    Vec3 at{};
    if (!evaluation_point(*d, q, x, h, delta, entry_of, at) || acceptable_on_boundary(*d, at, q.normal, t)) continue;
    throw SceneError(d->scene->where + ": " + d->scene->key + ": '" + d->scene->text + "' is not finite (NaN or infinity) at (" + text_of(at[0]) + ", " +
                     text_of(at[1]) + ", " + text_of(at[2]) + ") with normal (" + text_of(q.normal[0]) + ", " + text_of(q.normal[1]) + ", " +
                     text_of(q.normal[2]) + "), t = " + text_of(t) + ", a point " + (d->collar ? "of the collar outside" : "on") +
                     " the boundary; it must be finite everywhere it is used; check its sqrt, log and divisions there");
  }
}

void check_on_domain(const std::vector<VolumeData>& data, const DistanceField& field, const UniformGrid& grid, double t) {
  std::vector<const VolumeData*> varying;
  for (const VolumeData& d : data) {
    if (d.compiled == nullptr) continue;
    if (!d.compiled->is_constant()) {
      varying.push_back(&d);
    } else if (!acceptable(d, {0.0, 0.0, 0.0}, t)) {
      fail(d, {0.0, 0.0, 0.0}, t, true);
    }
  }
  if (varying.empty()) return;
  constexpr std::int64_t none = std::numeric_limits<std::int64_t>::max();
  std::atomic<std::int64_t> first{none};
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, grid.node_count(), 4096), [&](const auto& range) {
    for (std::int64_t i = range.begin(); i != range.end() && i < first.load(std::memory_order_relaxed); ++i) {
      const Vec3 x = grid.position(grid.coord(i));
      if (field.query(x).s > 0.0) continue;
      for (const VolumeData* d : varying) {
        if (acceptable(*d, x, t)) continue;
        std::int64_t seen = first.load();
        while (i < seen && !first.compare_exchange_weak(seen, i)) {}
        break;
      }
    }
  });
  if (first.load() == none) return;
  const Vec3 x = grid.position(grid.coord(first.load()));
  for (const VolumeData* d : varying)
    if (!acceptable(*d, x, t)) fail(*d, x, t);
}

}  // namespace nlgeo::app
