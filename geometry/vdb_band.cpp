#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tree/LeafManager.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <sstream>

#include <nlgeo/geometry/detail/openvdb_init.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/vdb_band.hpp>

namespace nlgeo {

struct VdbBand::Handle {
  openvdb::FloatGrid::Ptr grid;
  openvdb::Coord min;  // lowest active voxel (grid-relative index): node (0,0,0) of the UniformGrid
  // The mesh is moved by shift·h (a whole number of voxels, so the lattice is unchanged) to sit
  // near OpenVDB's origin: its float coordinates then keep their precision for parts placed far
  // from the origin. World index = grid index + shift.
  openvdb::Coord shift{0, 0, 0};
  Vec3 shift_world{0.0, 0.0, 0.0};
  ActiveSet active;
  std::vector<double> values;
  double voxel = 0.0;
  double half_width = 0.0;
  std::int64_t ambiguous = 0;
};

namespace {

void validate(const TriangleMesh& mesh, double voxel, double half_width_voxels) {
  if (!(voxel > 0.0) || !std::isfinite(voxel)) {
    std::ostringstream msg;
    msg << "voxel size must be a positive number, got " << voxel << "; pass e.g. --voxel 0.01 (world units)";
    throw ParameterError(msg.str());
  }
  if (!(half_width_voxels >= 1.0) || !std::isfinite(half_width_voxels)) {
    std::ostringstream msg;
    msg << "band half-width must be at least one voxel, got " << half_width_voxels << " voxels";
    throw ParameterError(msg.str());
  }
  const BoundingBox box = bounding_box(mesh);
  const double extent = box.max_extent();
  if (voxel > extent) {
    std::ostringstream msg;
    msg << "voxel size " << voxel << " is larger than the mesh (largest extent " << extent << "); use a voxel of at most " << extent / 10
        << " (a tenth of the part), or check the units";
    throw ParameterError(msg.str());
  }
  // OpenVDB coordinates are 32-bit and unchecked: stay far from overflow, and refuse bands that
  // cannot fit in memory rather than dying in the allocator.
  const double max_index = std::max({std::abs(box.min[0]), std::abs(box.min[1]), std::abs(box.min[2]), std::abs(box.max[0]),
                                     std::abs(box.max[1]), std::abs(box.max[2])}) /
                               voxel +
                           half_width_voxels;
  if (max_index > 1.0e9) {
    std::ostringstream msg;
    msg << "voxel size " << voxel << " puts the mesh at voxel index " << max_index
        << ", beyond OpenVDB's 32-bit coordinates; use a larger voxel or translate the mesh near the origin";
    throw ParameterError(msg.str());
  }
  const double estimate = surface_area(mesh) / (voxel * voxel) * 2.0 * half_width_voxels;
  if (estimate > 2.0e9) {
    std::ostringstream msg;
    msg << "voxel size " << voxel << " would make a band of about " << estimate << " voxels (~" << estimate * 60.0 / 1e9
        << " GB); use a larger voxel or a narrower band";
    throw ParameterError(msg.str());
  }
}

struct VdbMesh {
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> triangles;
};

/// The whole-voxel shift that brings the mesh's bounding-box centre to the origin.
openvdb::Coord centring_shift(const TriangleMesh& mesh, double voxel) {
  const BoundingBox box = bounding_box(mesh);
  const auto k = [&](int axis) {
    return static_cast<int>(
        std::llround(0.5 * (box.min[static_cast<std::size_t>(axis)] + box.max[static_cast<std::size_t>(axis)]) / voxel));
  };
  return {k(0), k(1), k(2)};
}

VdbMesh to_vdb(const TriangleMesh& mesh, const Vec3& shift) {
  VdbMesh out;
  out.points.reserve(mesh.vertices.size());
  for (const Vec3& v : mesh.vertices) {
    const Vec3 p = v - shift;
    out.points.emplace_back(static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2]));
  }
  out.triangles.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles)
    out.triangles.emplace_back(static_cast<openvdb::Index32>(t[0]), static_cast<openvdb::Index32>(t[1]),
                               static_cast<openvdb::Index32>(t[2]));
  return out;
}

}  // namespace

void ensure_openvdb_initialized() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

VdbBand::VdbBand(const TriangleMesh& mesh, const VdbBandOptions& options) : impl_(std::make_unique<Handle>()) {
  validate(mesh, options.voxel, options.half_width_voxels);
  ensure_openvdb_initialized();
  Handle& h = *impl_;
  h.voxel = options.voxel;
  h.half_width = options.half_width_voxels * options.voxel;
  h.shift = centring_shift(mesh, options.voxel);
  h.shift_world = {options.voxel * h.shift.x(), options.voxel * h.shift.y(), options.voxel * h.shift.z()};
  const VdbMesh vm = to_vdb(mesh, h.shift_world);
  const auto transform = openvdb::math::Transform::createLinearTransform(options.voxel);
  const auto width = static_cast<float>(options.half_width_voxels);
  if (options.vdb_sign) {
    // Without OpenVDB's removal of "intersecting" voxels: it takes voxels between two parts of
    // the surface closer than a voxel for debris of a self-intersection and drops them from the
    // band (nodes 0.02 from a face, in and beside a 0.02 gap at h = 0.031, came out as "far
    // inside"). Overlapping parts lose their buried faces before the band is built
    // (prepare_mesh), which is what that removal was for. Its renormalisation stays: it keeps
    // OpenVDB's own values (backend "vdb") within a voxel of the exact distances.
    std::vector<openvdb::Vec3s> index_points(vm.points.size());
    for (std::size_t p = 0; p < vm.points.size(); ++p) index_points[p] = transform->worldToIndex(vm.points[p]);
    const openvdb::tools::QuadAndTriangleDataAdapter<openvdb::Vec3s, openvdb::Vec3I> adapter(index_points, vm.triangles);
    h.grid = openvdb::tools::meshToVolume<openvdb::FloatGrid>(adapter, *transform, width, width,
                                                              openvdb::tools::DISABLE_INTERSECTING_VOXEL_REMOVAL);
  } else {
    if (!options.winding) throw ParameterError("an unsigned VDB band needs a winding number for its sign");
    h.grid = openvdb::tools::meshToUnsignedDistanceField<openvdb::FloatGrid>(*transform, vm.points, vm.triangles, {}, width);
  }
  if (!h.grid || h.grid->activeVoxelCount() == 0) {
    throw InputError(
        "OpenVDB produced an empty narrow band for this mesh and voxel size; the mesh may be degenerate "
        "(all faces flat or zero-area) or the voxel too large");
  }

  // Collect the active voxels (meshToVolume activates voxels only, never tiles) leaf by leaf
  // in parallel, each leaf writing at its prefix-sum offset, then sort by linear index.
  openvdb::tree::LeafManager<const openvdb::FloatTree> leaves(h.grid->tree());
  const std::size_t leaf_count = leaves.leafCount();
  std::vector<std::size_t> offset(leaf_count + 1, 0);
  for (std::size_t l = 0; l < leaf_count; ++l) offset[l + 1] = offset[l] + leaves.leaf(l).onVoxelCount();
  const openvdb::CoordBBox bbox = h.grid->evalActiveVoxelBoundingBox();
  const openvdb::Coord lo = bbox.min(), hi = bbox.max();
  h.min = lo;
  UniformGrid& g = h.active.grid;
  g.dimension = 3;
  g.spacing = options.voxel;
  g.origin = {options.voxel * (lo.x() + h.shift.x()), options.voxel * (lo.y() + h.shift.y()), options.voxel * (lo.z() + h.shift.z())};
  g.dims = {hi.x() - lo.x() + 1, hi.y() - lo.y() + 1, hi.z() - lo.z() + 1};
  std::vector<std::pair<std::int64_t, float>> keyed(offset.back());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaf_count, 16), [&](const auto& range) {
    for (std::size_t l = range.begin(); l != range.end(); ++l) {
      std::size_t k = offset[l];
      for (auto it = leaves.leaf(l).cbeginValueOn(); it; ++it) {
        const openvdb::Coord c = it.getCoord() - lo;
        keyed[k++] = {g.linear_index({c.x(), c.y(), c.z()}), *it};
      }
    }
  });
  tbb::parallel_sort(keyed.begin(), keyed.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  h.active.nodes.resize(keyed.size());
  h.values.resize(keyed.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, keyed.size(), 4096), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      h.active.nodes[i] = keyed[i].first;
      h.values[i] = static_cast<double>(keyed[i].second);
    }
  });

  if (!options.vdb_sign) {
    // Robust sign per active voxel, then flood the sign into the inactive tiles.
    std::vector<char> inside(h.values.size(), 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, h.values.size(), 1024), [&](const auto& range) {
      for (std::size_t a = range.begin(); a != range.end(); ++a) {
        const double w = options.winding(h.active.position(a));
        // On Γ itself w = 1/2 by definition; only nodes off Γ can be ambiguous.
        const bool off_surface = h.values[a] > 0.1 * options.voxel;
        inside[a] = static_cast<char>((w > 0.5 ? 1 : 0) | (off_surface && std::abs(w - 0.5) < 0.25 ? 2 : 0));
      }
    });
    auto acc = h.grid->getAccessor();
    for (std::size_t a = 0; a < h.values.size(); ++a) {
      h.ambiguous += (inside[a] & 2) ? 1 : 0;
      if (!(inside[a] & 1)) continue;
      h.values[a] = -h.values[a];
      const Coord c = h.active.coord(a);
      acc.setValueOnly(openvdb::Coord(c[0], c[1], c[2]) + lo, static_cast<float>(h.values[a]));
    }
    h.grid->setGridClass(openvdb::GRID_LEVEL_SET);
    openvdb::tools::signedFloodFill(h.grid->tree());
  }
  h.grid->setName("sdf");
}

VdbBand::~VdbBand() = default;

const ActiveSet& VdbBand::active() const { return impl_->active; }
const std::vector<double>& VdbBand::values() const { return impl_->values; }
const UniformGrid& VdbBand::grid() const { return impl_->active.grid; }
double VdbBand::half_width() const { return impl_->half_width; }
std::int64_t VdbBand::ambiguous_sign_voxels() const { return impl_->ambiguous; }
const VdbBand::Handle& VdbBand::handle() const { return *impl_; }

double VdbBand::sign_at(const Coord& c) const {
  const auto acc = impl_->grid->getConstAccessor();
  return acc.getValue(openvdb::Coord(c[0], c[1], c[2]) + impl_->min) < 0.0f ? -1.0 : 1.0;
}

std::vector<std::int8_t> VdbBand::node_signs() const {
  const Handle& h = *impl_;
  const UniformGrid& g = h.active.grid;
  std::vector<std::int8_t> out(static_cast<std::size_t>(g.node_count()));
  // One accessor per z-slab task: its node cache follows the x-fastest scan.
  tbb::parallel_for(tbb::blocked_range<int>(0, g.dims[2]), [&](const auto& range) {
    const auto acc = h.grid->getConstAccessor();
    for (int k = range.begin(); k != range.end(); ++k)
      for (int j = 0; j < g.dims[1]; ++j)
        for (int i = 0; i < g.dims[0]; ++i)
          out[static_cast<std::size_t>(g.linear_index({i, j, k}))] =
              acc.getValue(openvdb::Coord(i, j, k) + h.min) < 0.0f ? std::int8_t{-1} : std::int8_t{1};
  });
  return out;
}

bool VdbBand::inside(const Vec3& x) const {
  const auto acc = impl_->grid->getConstAccessor();
  const Vec3 r = x - impl_->shift_world;
  const openvdb::Vec3d index = impl_->grid->transform().worldToIndex(openvdb::Vec3d(r[0], r[1], r[2]));
  return acc.getValue(openvdb::Coord::round(index)) < 0.0f;
}

SurfacePoint VdbBand::query(const Vec3& x) const {
  const auto acc = impl_->grid->getConstAccessor();
  const Vec3 r = x - impl_->shift_world;
  const openvdb::Vec3d index = impl_->grid->transform().worldToIndex(openvdb::Vec3d(r[0], r[1], r[2]));
  auto sample = [&](const openvdb::Vec3d& p) { return static_cast<double>(openvdb::tools::BoxSampler::sample(acc, p)); };
  SurfacePoint sp;
  sp.s = sample(index);
  Vec3 gradient{};
  for (int k = 0; k < 3; ++k) {
    openvdb::Vec3d e(0.0);
    e[k] = 1.0;
    gradient[static_cast<std::size_t>(k)] = (sample(index + e) - sample(index - e)) / (2.0 * impl_->voxel);
  }
  sp.normal = normalized(gradient);
  sp.closest = x - sp.s * sp.normal;
  return sp;
}

std::vector<Vec3> VdbBand::normals() const {
  const Handle& h = *impl_;
  std::vector<Vec3> out(h.values.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, out.size(), 4096), [&](const auto& range) {
    const auto acc = h.grid->getConstAccessor();  // one accessor per task: its cache follows the scan
    for (std::size_t a = range.begin(); a != range.end(); ++a) {
      const Coord c = h.active.coord(a);
      const openvdb::Coord ijk = openvdb::Coord(c[0], c[1], c[2]) + h.min;
      Vec3 gradient{};
      for (int k = 0; k < 3; ++k) {
        openvdb::Coord e(0);
        e[k] = 1;
        gradient[static_cast<std::size_t>(k)] = static_cast<double>(acc.getValue(ijk + e)) - static_cast<double>(acc.getValue(ijk - e));
      }
      out[a] = normalized(gradient);
    }
  });
  return out;
}

BareVdbTiming time_bare_mesh_to_volume(const TriangleMesh& mesh, double voxel, double half_width_voxels) {
  validate(mesh, voxel, half_width_voxels);
  ensure_openvdb_initialized();
  const auto start = std::chrono::steady_clock::now();
  const VdbMesh vm = to_vdb(mesh, {0.0, 0.0, 0.0});
  const auto transform = openvdb::math::Transform::createLinearTransform(voxel);
  const auto grid =
      openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(*transform, vm.points, vm.triangles, static_cast<float>(half_width_voxels));
  const auto stop = std::chrono::steady_clock::now();
  return {std::chrono::duration<double>(stop - start).count(), static_cast<std::int64_t>(grid->activeVoxelCount())};
}

}  // namespace nlgeo
