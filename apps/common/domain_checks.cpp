#include "apps/common/domain_checks.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <optional>
#include <string>

#include <nlgeo/geometry/errors.hpp>

#include "apps/common/geometry_warnings.hpp"

namespace nlgeo::app {
namespace {

std::string point_text(const Vec3& x) { return "(" + short_number(x[0]) + ", " + short_number(x[1]) + ", " + short_number(x[2]) + ")"; }

/// The value of `e` at x, n, t (and u = 0), or nothing when it is not finite.
std::optional<double> value_at(const Expression& e, const Vec3& x, const Vec3& n, double t) {
  std::vector<double> v =
      e.variables().size() == 4 ? std::vector<double>{x[0], x[1], x[2], t} : std::vector<double>{x[0], x[1], x[2], n[0], n[1], n[2], t};
  v.resize(e.variables().size(), 0.0);
  try {
    return e(v);
  } catch (const Error&) {
    return std::nullopt;
  }
}

bool acceptable(const VolumeData& d, const Vec3& x, double t) {
  const std::optional<double> v = value_at(*d.compiled, x, {0.0, 0.0, 0.0}, t);
  return v && (!d.positive || *v > 0.0);
}

/// Where boundary datum `d` is evaluated for node x, or nothing when it is not used there.
std::optional<Vec3> boundary_site(const BoundaryData& d, const SurfacePoint& q, const Vec3& x, const DataSites& sites) {
  const auto region = static_cast<std::size_t>(std::max(0, q.region));
  if (!sites.entry_of.empty() && (region >= sites.entry_of.size() || sites.entry_of[region] != d.entry)) return std::nullopt;
  if (d.collar) return q.s > 0.0 && q.s <= sites.delta ? std::optional<Vec3>(x) : std::nullopt;
  return std::abs(q.s) <= sites.grid->spacing ? std::optional<Vec3>(q.closest) : std::nullopt;
}

[[noreturn]] void fail_volume(const VolumeData& d, const Vec3& x, double t, bool constant) {
  const std::optional<double> v = value_at(*d.compiled, x, {0.0, 0.0, 0.0}, t);
  const std::string where =
      constant ? std::string(" (a constant)") : " at " + point_text(x) + ", t = " + short_number(t) + ", a point inside the domain";
  const std::string need = !v ? "it must be finite everywhere in the domain; check its sqrt, log and divisions there"
                              : "it must be positive everywhere in the domain; check its sign there";
  throw SceneError(d.scene->where + ": " + d.scene->key + ": '" + d.scene->text + "' " +
                   (v ? "is " + short_number(*v) : "is not finite (NaN or infinity)") + where + "; " + need);
}

[[noreturn]] void fail_boundary(const BoundaryData& d, const Vec3& at, const Vec3& n, double t) {
  throw SceneError(d.scene->where + ": " + d.scene->key + ": '" + d.scene->text + "' is not finite (NaN or infinity) at " + point_text(at) +
                   " with normal " + point_text(n) + ", t = " + short_number(t) + ", a point " +
                   (d.collar ? "of the collar outside" : "on") +
                   " the boundary; it must be finite everywhere it is used; check its sqrt, log and divisions there");
}

/// The first datum that fails at node x (throws it), or returns when all hold there.
void check_node(const std::vector<const VolumeData*>& volume, const std::vector<const BoundaryData*>& boundary, const DataSites& sites,
                const Vec3& x, double t) {
  const SurfacePoint q = sites.field->query(x);
  if (q.s <= 0.0)
    for (const VolumeData* d : volume)
      if (!acceptable(*d, x, t)) fail_volume(*d, x, t, false);
  for (const BoundaryData* d : boundary)
    if (const std::optional<Vec3> at = boundary_site(*d, q, x, sites); at && !value_at(*d->compiled, *at, q.normal, t))
      fail_boundary(*d, *at, q.normal, t);
}

}  // namespace

void check_scene_data(const std::vector<VolumeData>& volume, const std::vector<BoundaryData>& boundary, const DataSites& sites, double t) {
  std::vector<const VolumeData*> varying_volume;
  for (const VolumeData& d : volume) {
    if (d.compiled == nullptr) continue;
    if (!d.compiled->is_constant())
      varying_volume.push_back(&d);
    else if (!acceptable(d, {0.0, 0.0, 0.0}, t))
      fail_volume(d, {0.0, 0.0, 0.0}, t, true);
  }
  std::vector<const BoundaryData*> varying_boundary;
  for (const BoundaryData& d : boundary)
    if (d.compiled != nullptr && !d.compiled->uses("u") && !d.compiled->is_constant()) varying_boundary.push_back(&d);
  if (varying_volume.empty() && varying_boundary.empty()) return;
  // One pass; the lowest failing node wins, so the message does not depend on the thread count.
  constexpr std::int64_t none = std::numeric_limits<std::int64_t>::max();
  std::atomic<std::int64_t> first{none};
  const UniformGrid& grid = *sites.grid;
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, grid.node_count(), 4096), [&](const auto& range) {
    for (std::int64_t i = range.begin(); i != range.end() && i < first.load(std::memory_order_relaxed); ++i) {
      try {
        check_node(varying_volume, varying_boundary, sites, grid.position(grid.coord(i)), t);
      } catch (const SceneError&) {
        std::int64_t seen = first.load();
        while (i < seen && !first.compare_exchange_weak(seen, i)) {
        }
        return;
      }
    }
  });
  if (first.load() != none) check_node(varying_volume, varying_boundary, sites, grid.position(grid.coord(first.load())), t);
}

}  // namespace nlgeo::app

namespace nlgeo::app {

std::uint64_t available_memory_bytes() {
  std::uint64_t available = 0;
  std::ifstream meminfo("/proc/meminfo");
  for (std::string key; meminfo >> key;) {
    std::uint64_t kb = 0;
    std::string unit;
    meminfo >> kb >> unit;
    if (key == "MemAvailable:") available = kb * 1024;
  }
  std::ifstream limit("/sys/fs/cgroup/memory.max");  // cgroup v2; "max" when unlimited
  std::uint64_t cap = 0;
  if (limit >> cap && cap > 0 && (available == 0 || cap < available)) available = cap;
  return available;
}

void refuse_beyond_memory(double bytes, const std::string& what, const std::string& knob) {
  const auto available = static_cast<double>(available_memory_bytes());
  if (available <= 0.0 || bytes <= available) return;
  throw ParameterError("the run needs at least " + short_number(bytes / 1e9) + " GB (" + what + ") but " + short_number(available / 1e9) +
                       " GB of memory are available; use a larger " + knob + " (and check the mesh's units)");
}

}  // namespace nlgeo::app
