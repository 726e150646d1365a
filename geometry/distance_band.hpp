// The signed-distance stage of the pipeline: a narrow band of grid nodes around Γ with s, n, p,
// closest triangle and region at each node, and inside/outside known everywhere.
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlgeo/geometry/progress.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>
#include <nlgeo/geometry/uniform_grid.hpp>

namespace nlgeo {

class VdbBand;
class ExactDistance;

/// Which values the band carries.
enum class DistanceBackend {
  /// OpenVDB topology and sign, exact CGAL closest-point distances as values (default).
  exact,
  /// OpenVDB's own narrow-band values (faster, not exact: error reported by the exact path).
  vdb,
};

/// Where the sign comes from.
enum class SignSource {
  /// OpenVDB's flood fill for closed, consistently oriented meshes; the generalised winding
  /// number otherwise (flood fill fails on open meshes).
  automatic,
  /// Always OpenVDB's flood fill.
  vdb,
  /// Always the generalised winding number.
  winding,
};

/// Every DistanceBackend, in the order their names are listed: the one list every reader (scene,
/// command line, Python) accepts.
inline constexpr std::array kDistanceBackends{DistanceBackend::exact, DistanceBackend::vdb};
/// Every SignSource, in the order their names are listed.
inline constexpr std::array kSignSources{SignSource::automatic, SignSource::vdb, SignSource::winding};

/// The name of `backend`: "exact" or "vdb" (what parse_distance_backend() reads).
inline std::string to_string(DistanceBackend backend) { return backend == DistanceBackend::exact ? "exact" : "vdb"; }
/// The backend named "exact" or "vdb" (the spelling of to_string()).
/// @throw ParameterError for another name; the message lists the valid ones.
DistanceBackend parse_distance_backend(const std::string& name);
/// The name of `sign`: "auto", "vdb" or "winding" (what parse_sign_source() reads).
inline std::string to_string(SignSource sign) {
  switch (sign) {
    case SignSource::automatic:
      return "auto";
    case SignSource::vdb:
      return "vdb";
    case SignSource::winding:
      return "winding";
  }
  return "?";
}
/// The sign source named "auto", "vdb" or "winding" (the spelling of to_string()).
/// @throw ParameterError for another name; the message lists the valid ones.
SignSource parse_sign_source(const std::string& name);

/// Options of build_distance_band.
struct DistanceBandOptions {
  /// Voxel size h, world units (voxel ijk is centred at h·ijk).
  double voxel = 0.0;
  /// Half-width of the band the caller needs, world units: every node with |s| < half_width is
  /// in the band. The caller derives it (largest of boundary-layer width, horizon δ, ...).
  double half_width = 0.0;
  /// Where the band's values s (and normals, closest points) come from.
  DistanceBackend backend = DistanceBackend::exact;
  /// How inside/outside is decided (see SignSource; with the exact backend, `automatic` on a closed mesh uses the
  /// exact pseudo-normal sign instead of the flood fill).
  SignSource sign = SignSource::automatic;
  /// Compute normals and closest points (and with the exact backend, triangles and regions).
  bool closest_points = true;
  /// A distributed MPI build: called once OpenVDB's band exists, with its grid and its
  /// inside/outside test (valid everywhere), it returns the world z-range [first, second] this
  /// rank needs; only band nodes in it are kept and get exact distances, while inside/outside
  /// stays known everywhere. Empty: the whole band.
  std::function<std::pair<double, double>(const UniformGrid& grid, const std::function<bool(const Vec3&)>& inside)> z_range = {};
};

/// Wall-clock seconds of one sub-stage.
struct StageTime {
  /// Sub-stage identifier, e.g. "build-search-structures", "openvdb-band", "exact-distances".
  std::string name;
  /// Wall-clock time it took, seconds.
  double seconds = 0.0;
};

/// The band and what was measured while building it.
struct DistanceBand {
  /// The band's nodes: OpenVDB's active voxels (ijk centred at h·ijk), restricted to the rank's z-range when
  /// DistanceBandOptions::z_range is set. Every per-node vector below is aligned with active.nodes.
  ActiveSet active;
  /// Signed distance at each active node, world units, negative inside.
  std::vector<double> s;
  /// Outward unit normal at each active node (empty unless closest_points).
  std::vector<Vec3> normal;
  /// Closest point on Γ of each active node, world space (empty unless closest_points; with the vdb
  /// backend it is x − s n).
  std::vector<Vec3> closest;
  /// Closest triangle (index into the mesh's triangles) of each node (exact backend with closest_points; else empty).
  std::vector<int> triangle;
  /// Region (index into the mesh's region_names) of that closest triangle; same availability as `triangle`.
  std::vector<int> region;
  /// Inside/outside anywhere, and the raw OpenVDB grid (for .vdb export).
  std::shared_ptr<const VdbBand> vdb;
  /// "pseudo-normal" (exact backend, closed mesh), "vdb-flood-fill" (vdb backend, closed mesh)
  /// or "winding-number" (open meshes, or when asked).
  std::string sign_method;
  /// Half width actually requested from OpenVDB, in voxels (needed width plus a one-voxel margin).
  double vdb_half_width_voxels = 0.0;
  /// With the exact backend: OpenVDB's value error |s_vdb − s_exact| / h over the nodes with
  /// |s_exact| < half_width: the mean (0 with the vdb backend).
  double vdb_error_mean_voxels = 0.0;
  /// The worst such error over the same nodes, in voxels (0 with the vdb backend).
  double vdb_error_max_voxels = 0.0;
  /// Exact backend on a closed mesh: band nodes where OpenVDB's flood-fill sign differs from the
  /// exact pseudo-normal sign (measured, not hidden).
  std::int64_t vdb_sign_disagreements = 0;
  /// Of those, the nodes farther than half a voxel from Γ, where the winding number decided
  /// (self-intersecting closed meshes: overlaps of components).
  std::int64_t winding_arbitrated_nodes = 0;
  /// Winding-number sign: band nodes with w in (1/4, 3/4), near holes, where the sign is a
  /// judgement rather than a fact.
  std::int64_t ambiguous_sign_nodes = 0;
  /// Wall-clock time of each sub-stage of the build, in the order they ran.
  std::vector<StageTime> stages;
};

/// Builds the band: OpenVDB meshToVolume for topology and inside/outside, the requested sign,
/// and the backend's values. Deterministic: identical results for any thread count.
/// @param mesh the surface Γ, world units; closed and consistently oriented for the pseudo-normal or flood-fill sign,
///        any mesh (open, self-intersecting) with the winding-number sign.
/// @param options voxel h, the half width needed, backend, sign source and whether closest points are computed.
/// @param exact an exact backend built on the same mesh, or null (one is built when needed).
/// @param progress reports stage "exact distances" with its fraction, from worker threads; an
///        exception thrown from it cancels the build and propagates (geometry/progress.hpp).
/// @return the band's nodes with s (negative inside) and, if asked, normals, closest points, triangles and regions.
/// @throw ParameterError for a non-positive voxel or band, or a voxel larger than the mesh.
/// @throw InputError when OpenVDB returns an empty band.
DistanceBand build_distance_band(const TriangleMesh& mesh, const DistanceBandOptions& options, const ExactDistance* exact = nullptr,
                                 const ProgressFn& progress = {});

/// True when every edge is used by exactly two triangles traversing it in opposite directions.
bool is_closed_and_oriented(const TriangleMesh& mesh);

}  // namespace nlgeo
