// OpenVDB (.vdb) export of band fields, for OpenVDB, Blender and Houdini users, and the reader
// the tests use to check what was written.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "geometry/uniform_grid.hpp"

namespace nlgeo {

/// One grid to write: values over the active nodes (node-major, `components` = 1 or 3).
struct VdbField {
  std::string name;
  int components = 1;
  std::vector<double> values;
  /// Store as Int32Grid (region ids) instead of FloatGrid.
  bool integer = false;
  /// A level set: tagged GRID_LEVEL_SET, background = `background`, and the sign of the band is
  /// flood-filled into the inactive tiles so inside/outside survives the export.
  bool level_set = false;
  double background = 0.0;
};

/// Writes the fields as grids sharing one linear transform of voxel size active.grid.spacing;
/// voxel index = node coordinate + origin / h (so world positions are preserved).
/// Written to a temporary file and renamed, so a failure leaves nothing behind.
/// @throw OutputError when the file cannot be written; ParameterError on a size mismatch.
void write_vdb(const std::filesystem::path& path, const ActiveSet& active, const std::vector<VdbField>& fields);

/// What a .vdb file holds, as read by OpenVDB's io::File.
struct VdbGridInfo {
  std::string name;
  std::string type;
  std::int64_t active_voxels = 0;
  double voxel_size = 0.0;
  bool level_set = false;
};

/// Lists the grids of a .vdb file. @throw InputError when OpenVDB cannot read it.
std::vector<VdbGridInfo> read_vdb_info(const std::filesystem::path& path);

/// Reads grid `name` at world points (values at the voxels containing them; components per
/// point = 1, or 3 for vector grids). @throw InputError for a missing file or grid.
std::vector<double> read_vdb_values(const std::filesystem::path& path, const std::string& name, const std::vector<Vec3>& world_points);

}  // namespace nlgeo
