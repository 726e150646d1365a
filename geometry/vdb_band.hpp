// The `vdb` backend: an OpenVDB narrow-band level set of a mesh (tools::meshToVolume).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include <nlgeo/geometry/surface_query.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>
#include <nlgeo/geometry/uniform_grid.hpp>

namespace nlgeo {

/// How the band is built.
struct VdbBandOptions {
  /// Voxel size h, world units. Voxel (i, j, k) is centred at h·(i, j, k).
  double voxel = 0.0;
  /// Half-width of the band in voxels (OpenVDB's units): every voxel with |s| < half_width·h is
  /// active. Derived by the caller from what it needs; never a fixed guess.
  double half_width_voxels = 3.0;
  /// Closed, consistently oriented mesh: OpenVDB computes the sign (flood fill). Otherwise an
  /// unsigned band is built and `sign_of` gives the sign of every active voxel, after which
  /// the inactive tiles are flood-filled from the band so inside/outside is known everywhere.
  bool vdb_sign = true;
  /// Generalised winding number at a world point, used for the sign when vdb_sign is false
  /// (inside ⇔ w > 1/2). Called from several threads.
  std::function<double(const Vec3&)> winding;
};

/// A narrow-band level set held by OpenVDB. Queries are thread-safe.
class VdbBand final : public DistanceField {
 public:
  /// Runs meshToVolume (and the robust sign when asked).
  /// @throw ParameterError when the voxel size is not positive/finite or the grid would overflow
  ///        OpenVDB's 32-bit coordinates; InputError when the result is empty.
  VdbBand(const TriangleMesh& mesh, const VdbBandOptions& options);
  ~VdbBand() override;
  VdbBand(const VdbBand&) = delete;
  VdbBand& operator=(const VdbBand&) = delete;

  /// Trilinear s, gradient normal and p = x − s n. Outside the band s is ±(half width)·h with
  /// the correct sign (the flood-filled tiles), the normal is zero there.
  SurfacePoint query(const Vec3& x) const override;
  /// Active voxel coordinates (sorted by x-fastest linear index of `grid()`) and their values.
  const ActiveSet& active() const;
  /// OpenVDB's signed distance at each active voxel, world units, aligned with active().nodes.
  const std::vector<double>& values() const;
  /// The tight uniform grid around the band (origin at the lowest active voxel).
  const UniformGrid& grid() const;
  /// Inside test anywhere (band or flood-filled tiles): value at the voxel containing x < 0.
  bool inside(const Vec3& x) const;
  /// Sign at node c of grid(): −1 inside, +1 outside (valid for every node, active or not).
  double sign_at(const Coord& c) const;
  /// sign_at for every node of grid() (x fastest), computed in parallel: for dense exports.
  std::vector<std::int8_t> node_signs() const;
  /// Unit normals at the active voxels from central differences of OpenVDB's values (aligned
  /// with active().nodes); zero where the gradient vanishes.
  std::vector<Vec3> normals() const;
  /// With the winding-number sign: active voxels farther than a tenth of a voxel from Γ whose w
  /// lies in (1/4, 3/4): the surface only partly encloses them (near holes), so their sign is a
  /// judgement, not a fact.
  std::int64_t ambiguous_sign_voxels() const;
  /// Half width in world units.
  double half_width() const;
  /// The OpenVDB state behind the band (its FloatGrid, lattice shift, active set and values);
  /// defined only in vdb_band.cpp, so only code that sees that definition can use it.
  struct Handle;
  /// The band's OpenVDB state, owned by the band (valid for its lifetime).
  const Handle& handle() const;

 private:
  std::unique_ptr<Handle> impl_;
};

/// Seconds taken by a bare meshToVolume call on the same mesh and settings (the baseline of
/// `nlgeo bench sdf`), and the active voxel count it produced.
struct BareVdbTiming {
  double seconds = 0.0;            ///< Wall-clock time of the meshToLevelSet call alone, seconds.
  std::int64_t active_voxels = 0;  ///< Active voxels of the grid it produced.
};
/// Times OpenVDB's meshToLevelSet on `mesh` with voxel size `voxel` (world units) and a band of
/// `half_width_voxels`. @throw ParameterError for the same invalid settings as VdbBand.
BareVdbTiming time_bare_mesh_to_volume(const TriangleMesh& mesh, double voxel, double half_width_voxels);

}  // namespace nlgeo
