#include "apps/domain_checks.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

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

}  // namespace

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
