// A built narrow band as a DistanceField: the stage that feeds the nonlocal discretisation from
// the signed-distance stage instead of querying the mesh again at every grid node.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <utility>
#include <vector>

#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/surface_query.hpp>

namespace nlgeo {

/// Answers queries at the band's lattice nodes (x = h·ijk) from the values the band stores: s,
/// normal, closest point, triangle and region. Away from the lattice it defers to `fallback`;
/// lattice nodes outside the band get s = ±(band half width) with the band's inside/outside sign,
/// a zero normal and region 0 (what OpenVDB's background tiles say: "far inside" or "far outside").
///
/// When the band was built without closest points, normals are central differences of s over
/// the band (one-sided at its rim) and closest points p = x − s n; regions are then all 0. With
/// closest triangles and a `surface_normal`, the normal is that surface's at the closest point
/// (e.g. interpolated corner normals, geometry/smooth_normals), turned to agree with ∇s.
/// Immutable after construction; thread-safe. The band (and fallback) must outlive it.
class BandField final : public DistanceField {
 public:
  /// @param band      a band from build_distance_band (its `vdb` member gives inside/outside).
  /// @param fallback  field for off-lattice queries (e.g. the exact backend), or null: such a
  ///                  query then throws ParameterError.
  /// @param surface_normal  n(triangle, p) at closest point p of triangle, or empty: ∇s.
  BandField(const DistanceBand& band, const DistanceField* fallback, std::function<Vec3(int triangle, const Vec3& p)> surface_normal = {});

  SurfacePoint query(const Vec3& x) const override;

  /// Voxel size h of the band's lattice, world units.
  double voxel() const { return band_->active.grid.spacing; }
  /// `bounds` grown to lattice half-voxels (min = (i − ½)h), so that a grid of cell centres
  /// aligned with its min corner (nonlocal/problem's covering grid) has its nodes on the lattice.
  BoundingBox aligned_bounds(const BoundingBox& bounds) const;

 private:
  const DistanceBand* band_;
  const DistanceField* fallback_;
  std::function<Vec3(int, const Vec3&)> surface_normal_;
  std::vector<Vec3> normal_;  // derived normals when the band has none
  double far_ = 0.0;          // |s| reported outside the band
};

/// A feature of Ω thinner than a given width: where the medial axis (ridge of the depth −s, with
/// the two nearest parts of Γ facing each other) lies at depth below `below`.
struct ThinFeature {
  /// Smallest depth of such a ridge node (half the local thickness), world units; +∞ when none.
  double half_thickness = std::numeric_limits<double>::infinity();
  /// Ridge nodes shallower than `below`.
  std::int64_t nodes = 0;
  /// Lattice position (world coordinates) of one of the shallowest such ridge nodes (the first found in
  /// band order); the origin when `nodes` is 0.
  Vec3 where{0.0, 0.0, 0.0};
  /// Band nodes inside Ω (for scale: the ridge of a thin wall is a sheet of nodes, the tip of a
  /// horn or cone only a handful).
  std::int64_t inside_nodes = 0;
};

/// Which side of Γ a thin feature is measured on: Ω's own walls, or the gaps of the outside
/// between two parts of Γ that face each other (slots, nearly touching bodies).
enum class FeatureSide { inside, outside };

/// Finds ridge nodes of the depth inside Ω within the band: inside nodes whose six neighbours are
/// in the band, with the two along some axis no deeper and their gradients more than 120° apart,
/// and whose central-difference gradient |∇s| < 0.6: between opposite
/// walls the difference across the ridge is at most 1/2 on the grid, at a right-angled convex edge
/// (where the depth also has a ridge, but the part is not thin) it is about 0.71.
/// Detects plates, fins and walls thinner than 2·below; the band must be at least `below` wide.
/// With `side` outside, the same on the distance s > 0: gaps narrower than 2·below, with
/// half_thickness half the gap's width and inside_nodes counting the band's outside nodes.
/// `z_range`: only nodes with z in [first, second) count (a distributed build's own planes).
ThinFeature thinnest_feature(const DistanceBand& band, double below, FeatureSide side = FeatureSide::inside,
                             std::pair<double, double> z_range = {-HUGE_VAL, HUGE_VAL});

}  // namespace nlgeo
