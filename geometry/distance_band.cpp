#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <sstream>
#include <unordered_map>

#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/named_enum.hpp>
#include <nlgeo/geometry/vdb_band.hpp>
#include <nlgeo/geometry/winding_number.hpp>

namespace nlgeo {

DistanceBackend parse_distance_backend(const std::string& name) {
  return parse_named_enum<DistanceBackend>(name, kDistanceBackends, "distance backend");
}

SignSource parse_sign_source(const std::string& name) { return parse_named_enum<SignSource>(name, kSignSources, "sign method"); }
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// Fixed chunking so per-chunk hints (and therefore results) never depend on the thread count.
constexpr std::size_t kChunk = 512;

}  // namespace

bool is_closed_and_oriented(const TriangleMesh& mesh) {
  std::unordered_map<std::uint64_t, int> directed;  // directed edge → count
  directed.reserve(mesh.triangles.size() * 3);
  for (const auto& t : mesh.triangles)
    for (int k = 0; k < 3; ++k) {
      const auto a = static_cast<std::uint64_t>(t[static_cast<std::size_t>(k)]);
      const auto b = static_cast<std::uint64_t>(t[static_cast<std::size_t>((k + 1) % 3)]);
      if (a == b) return false;
      if (++directed[(a << 32) | b] > 1) return false;
    }
  for (const auto& [key, count] : directed) {
    const std::uint64_t reverse = ((key & 0xffffffffu) << 32) | (key >> 32);
    if (directed.find(reverse) == directed.end()) return false;
  }
  return true;
}

namespace {

/// The band nodes options.z_range keeps (all without one): nodes are sorted, z slowest, so a
/// z-range is one range of them.
std::pair<std::size_t, std::size_t> kept_nodes(const ActiveSet& active, const DistanceBandOptions& options, const VdbBand& vdb) {
  if (!options.z_range) return {0, active.size()};
  const UniformGrid& g = active.grid;
  const auto [z0, z1] = options.z_range(g, [&vdb](const Vec3& x) { return vdb.inside(x); });
  const double k0 = std::clamp(std::ceil((z0 - g.origin[2]) / g.spacing), 0.0, static_cast<double>(g.dims[2]));
  const double k1 = std::clamp(std::floor((z1 - g.origin[2]) / g.spacing) + 1.0, k0, static_cast<double>(g.dims[2]));
  const std::int64_t plane = static_cast<std::int64_t>(g.dims[0]) * g.dims[1];
  auto at = [&](double k) {
    return static_cast<std::size_t>(std::lower_bound(active.nodes.begin(), active.nodes.end(), static_cast<std::int64_t>(k) * plane) -
                                    active.nodes.begin());
  };
  return {at(k0), at(k1)};
}

}  // namespace

DistanceBand build_distance_band(const TriangleMesh& mesh, const DistanceBandOptions& options, const ExactDistance* exact,
                                 const ProgressFn& progress) {
  if (!(options.half_width > 0.0) || !std::isfinite(options.half_width)) {
    std::ostringstream msg;
    msg << "band half-width must be a positive number, got " << options.half_width << "; pass e.g. --band 0.05 (world units)";
    throw ParameterError(msg.str());
  }
  DistanceBand band;
  auto t0 = Clock::now();
  const bool closed = is_closed_and_oriented(mesh);
  const bool use_winding = options.sign == SignSource::winding || (options.sign == SignSource::automatic && !closed);
  // Closed meshes with the exact backend get the exact pseudo-normal sign unless the flood fill is
  // asked for explicitly.
  const bool use_pseudo = !use_winding && options.backend == DistanceBackend::exact && options.sign == SignSource::automatic;
  band.sign_method = use_winding ? "winding-number" : use_pseudo ? "pseudo-normal" : "vdb-flood-fill";

  std::unique_ptr<ExactDistance> owned_exact;
  std::unique_ptr<WindingNumber> owned_winding;
  const bool need_exact = options.backend == DistanceBackend::exact;
  if (need_exact && exact == nullptr) {
    owned_exact = std::make_unique<ExactDistance>(mesh);
    exact = owned_exact.get();
  }
  std::function<double(const Vec3&)> winding;
  if (use_winding) {
    if (exact != nullptr) {
      winding = [exact](const Vec3& x) { return exact->winding_number(x); };
    } else {
      owned_winding = std::make_unique<WindingNumber>(mesh);
      winding = [w = owned_winding.get()](const Vec3& x) { return (*w)(x); };
    }
  }
  band.stages.push_back({"build-search-structures", seconds_since(t0)});

  // One voxel of margin: OpenVDB's values at the edge of its band are off by up to a voxel.
  t0 = Clock::now();
  band.vdb_half_width_voxels = std::ceil(options.half_width / options.voxel) + 1.0;
  VdbBandOptions vdb_options{
      .voxel = options.voxel, .half_width_voxels = band.vdb_half_width_voxels, .vdb_sign = !use_winding, .winding = winding};
  auto vdb = std::make_shared<VdbBand>(mesh, vdb_options);
  band.stages.push_back({use_winding ? "openvdb-band+winding-sign" : "openvdb-band", seconds_since(t0)});
  band.active = vdb->active();
  band.ambiguous_sign_nodes = vdb->ambiguous_sign_voxels();
  const auto [keep_first, keep_last] = kept_nodes(band.active, options, *vdb);
  const auto first = static_cast<std::ptrdiff_t>(keep_first), last = static_cast<std::ptrdiff_t>(keep_last);
  band.active.nodes = std::vector<std::int64_t>(band.active.nodes.begin() + first, band.active.nodes.begin() + last);
  const std::vector<double> vdb_values(vdb->values().begin() + first, vdb->values().begin() + last);
  const std::size_t n = band.active.size();

  t0 = Clock::now();
  if (!need_exact) {
    band.s = vdb_values;
    if (options.closest_points) {
      const std::vector<Vec3> normals = vdb->normals();
      band.normal = std::vector<Vec3>(normals.begin() + first, normals.begin() + last);
      band.closest.resize(n);
      for (std::size_t a = 0; a < n; ++a) band.closest[a] = band.active.position(a) - band.s[a] * band.normal[a];
    }
    band.stages.push_back({"vdb-normals", seconds_since(t0)});
  } else {
    band.s.resize(n);
    if (options.closest_points) {
      band.normal.resize(n);
      band.closest.resize(n);
      band.triangle.resize(n);
      band.region.resize(n);
    }
    const std::size_t chunks = (n + kChunk - 1) / kChunk;
    std::vector<std::int64_t> sign_disagreements(chunks, 0), arbitrated(chunks, 0);
    std::atomic<std::size_t> chunks_done{0};
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, chunks), [&](const auto& range) {
      for (std::size_t chunk = range.begin(); chunk != range.end(); ++chunk) {
        if (progress)
          report_progress(progress, "exact distances", static_cast<double>(chunks_done.fetch_add(1) + 1) / static_cast<double>(chunks));
        const std::size_t begin = chunk * kChunk, end = std::min(n, begin + kChunk);
        Vec3 hint{};
        int hint_triangle = -1;
        for (std::size_t a = begin; a < end; ++a) {
          const Vec3 x = band.active.position(a);
          Vec3 p{};
          int tri = -1;
          const double d = hint_triangle >= 0 ? exact->unsigned_distance_with_hint(x, hint, hint_triangle, &p, &tri)
                                              : exact->unsigned_distance(x, &p, &tri);
          hint = p;
          hint_triangle = tri;
          // Open meshes: the band already carries the winding-number sign. Closed meshes: the
          // exact pseudo-normal sign, since OpenVDB's flood-fill sign is wrong for a few voxels
          // within a few hundredths of a voxel of Γ. The pseudo-normal is relative to the nearest
          // sheet only, so where a closed mesh intersects itself (a point inside one component,
          // nearest to another's surface) it is wrong; there it disagrees with the flood fill
          // far from Γ, and the winding number (≥ 1 in an overlap) settles the sign.
          bool is_inside = use_pseudo ? exact->inside_closed(x, tri) : vdb_values[a] < 0.0;
          if (use_pseudo && d > 0.0 && is_inside != (vdb_values[a] < 0.0)) {
            ++sign_disagreements[chunk];
            if (d > 0.5 * options.voxel) {
              is_inside = exact->inside(x);
              ++arbitrated[chunk];
            }
          }
          const double sign = is_inside ? -1.0 : 1.0;
          band.s[a] = sign * d;
          if (options.closest_points) {
            band.closest[a] = p;
            band.triangle[a] = tri;
            band.region[a] = mesh.triangle_region.empty() ? 0 : mesh.triangle_region[static_cast<std::size_t>(tri)];
            const double scale = norm(x) + norm(p) + 1.0;
            band.normal[a] = d > 1e-12 * scale ? (sign / d) * (x - p) : normalized(triangle_area_normal(mesh, tri));
          }
        }
      }
    });
    band.stages.push_back({"exact-distances", seconds_since(t0)});
    // OpenVDB's error, measured where the band is meant to be accurate.
    double sum = 0.0, worst = 0.0;
    std::int64_t count = 0;
    for (std::size_t a = 0; a < n; ++a) {
      if (std::abs(band.s[a]) >= options.half_width) continue;
      const double e = std::abs(vdb_values[a] - band.s[a]) / options.voxel;
      sum += e;
      worst = std::max(worst, e);
      ++count;
    }
    band.vdb_error_mean_voxels = count > 0 ? sum / static_cast<double>(count) : 0.0;
    band.vdb_error_max_voxels = worst;
    for (std::int64_t d : sign_disagreements) band.vdb_sign_disagreements += d;
    for (std::int64_t d : arbitrated) band.winding_arbitrated_nodes += d;
  }
  band.vdb = std::move(vdb);
  return band;
}

}  // namespace nlgeo
