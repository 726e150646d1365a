#include <openvdb/openvdb.h>
#include <openvdb/tools/SignedFloodFill.h>

#include <cmath>

#include <nlgeo/geometry/atomic_file.hpp>
#include <nlgeo/geometry/detail/openvdb_init.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/vdb_writer.hpp>

namespace nlgeo {
namespace {

openvdb::Coord index_offset(const UniformGrid& grid) {
  return {static_cast<int>(std::lround(grid.origin[0] / grid.spacing)), static_cast<int>(std::lround(grid.origin[1] / grid.spacing)),
          static_cast<int>(std::lround(grid.origin[2] / grid.spacing))};
}

template <typename GridT, typename Convert>
typename GridT::Ptr make_grid(const ActiveSet& active, const VdbField& field, const openvdb::math::Transform::Ptr& xform,
                              typename GridT::ValueType background, Convert convert) {
  auto grid = GridT::create(background);
  grid->setTransform(xform);
  grid->setName(field.name);
  auto acc = grid->getAccessor();
  const openvdb::Coord offset = index_offset(active.grid);
  for (std::size_t a = 0; a < active.size(); ++a) {
    const Coord c = active.coord(a);
    acc.setValue(openvdb::Coord(c[0], c[1], c[2]) + offset, convert(&field.values[a * static_cast<std::size_t>(field.components)]));
  }
  return grid;
}

}  // namespace

void write_vdb(const std::filesystem::path& path, const ActiveSet& active, const std::vector<VdbField>& fields) {
  ensure_openvdb_initialized();
  const auto xform = openvdb::math::Transform::createLinearTransform(active.grid.spacing);
  openvdb::GridPtrVec grids;
  for (const VdbField& field : fields) {
    if (field.values.size() != active.size() * static_cast<std::size_t>(field.components))
      throw ParameterError("vdb field '" + field.name + "' has " + std::to_string(field.values.size()) + " values for " +
                           std::to_string(active.size()) + " nodes");
    if (field.integer) {
      grids.push_back(make_grid<openvdb::Int32Grid>(active, field, xform, 0,
                                                    [](const double* v) { return static_cast<openvdb::Int32>(std::lround(*v)); }));
    } else if (field.components == 3) {
      grids.push_back(make_grid<openvdb::Vec3SGrid>(active, field, xform, openvdb::Vec3s(0.0f), [](const double* v) {
        return openvdb::Vec3s(static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2]));
      }));
    } else {
      auto grid = make_grid<openvdb::FloatGrid>(active, field, xform, static_cast<float>(field.background),
                                                [](const double* v) { return static_cast<float>(*v); });
      if (field.level_set) {
        grid->setGridClass(openvdb::GRID_LEVEL_SET);
        openvdb::tools::signedFloodFill(grid->tree());
      }
      grids.push_back(grid);
    }
  }
  // OpenVDB writes by path: it writes the temporary that AtomicFile created, which is renamed
  // into place only when the whole file is written.
  AtomicFile file(path);
  try {
    openvdb::io::File vdb(file.temporary().string());
    vdb.write(grids);
    vdb.close();
  } catch (const openvdb::Exception& e) {
    throw OutputError("cannot write " + path.string() + ": " + e.what());
  }
  file.commit();
}

std::vector<VdbGridInfo> read_vdb_info(const std::filesystem::path& path) {
  ensure_openvdb_initialized();
  std::vector<VdbGridInfo> out;
  try {
    openvdb::io::File file(path.string());
    file.open();
    const openvdb::GridPtrVecPtr grids = file.getGrids();  // keep alive: range-for would not
    for (const auto& base : *grids) {
      out.push_back({base->getName(), base->type(), static_cast<std::int64_t>(base->activeVoxelCount()), base->voxelSize()[0],
                     base->getGridClass() == openvdb::GRID_LEVEL_SET});
    }
    file.close();
  } catch (const openvdb::Exception& e) {
    throw InputError("cannot read " + path.string() + " as an OpenVDB file: " + e.what());
  }
  return out;
}

std::vector<double> read_vdb_values(const std::filesystem::path& path, const std::string& name, const std::vector<Vec3>& world_points) {
  ensure_openvdb_initialized();
  openvdb::GridBase::Ptr base;
  try {
    openvdb::io::File file(path.string());
    file.open();
    if (!file.hasGrid(name)) throw InputError("OpenVDB file " + path.string() + " has no grid named '" + name + "'");
    base = file.readGrid(name);
    file.close();
  } catch (const openvdb::Exception& e) {
    throw InputError("cannot read " + path.string() + " as an OpenVDB file: " + e.what());
  }
  std::vector<double> out;
  auto index_of = [&](const Vec3& p) { return openvdb::Coord::round(base->transform().worldToIndex(openvdb::Vec3d(p[0], p[1], p[2]))); };
  if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(base)) {
    auto acc = f->getConstAccessor();
    for (const Vec3& p : world_points) out.push_back(static_cast<double>(acc.getValue(index_of(p))));
  } else if (auto v = openvdb::gridPtrCast<openvdb::Vec3SGrid>(base)) {
    auto acc = v->getConstAccessor();
    for (const Vec3& p : world_points) {
      const openvdb::Vec3s value = acc.getValue(index_of(p));
      for (int k = 0; k < 3; ++k) out.push_back(static_cast<double>(value[k]));
    }
  } else if (auto i = openvdb::gridPtrCast<openvdb::Int32Grid>(base)) {
    auto acc = i->getConstAccessor();
    for (const Vec3& p : world_points) out.push_back(static_cast<double>(acc.getValue(index_of(p))));
  } else {
    throw InputError("grid '" + name + "' has unsupported type " + base->type());
  }
  return out;
}

}  // namespace nlgeo
