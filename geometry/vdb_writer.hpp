// OpenVDB (.vdb) export of band fields, for OpenVDB, Blender and Houdini users, and the reader
// the tests use to check what was written.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlgeo/geometry/uniform_grid.hpp>

namespace nlgeo {

/// One grid to write: values over the active nodes (node-major, `components` = 1 or 3).
struct VdbField {
  /// Grid name in the file (what OpenVDB, Blender and Houdini show).
  std::string name;
  /// Values per node: 1 (a FloatGrid, or Int32Grid when `integer`) or 3 (a Vec3SGrid).
  int components = 1;
  /// components × active.size() values, node-major, aligned with the ActiveSet's nodes.
  std::vector<double> values;
  /// Store as Int32Grid (region ids) instead of FloatGrid.
  bool integer = false;
  /// A level set: tagged GRID_LEVEL_SET, background = `background`, and the sign of the band is
  /// flood-filled into the inactive tiles so inside/outside survives the export.
  bool level_set = false;
  /// Value of the inactive voxels of a scalar float grid (for a level set, the magnitude the flood
  /// fill gives them, signed); integer and vector grids use 0.
  double background = 0.0;
};

/// Writes the fields as grids sharing one linear transform of voxel size active.grid.spacing;
/// voxel index = node coordinate + origin / h (so world positions are preserved).
/// Written to a temporary file and renamed, so a failure leaves nothing behind.
/// @throw OutputError when the file cannot be written; ParameterError on a size mismatch.
void write_vdb(const std::filesystem::path& path, const ActiveSet& active, const std::vector<VdbField>& fields);

/// What a .vdb file holds, as read by OpenVDB's io::File.
struct VdbGridInfo {
  std::string name;                ///< The grid's name.
  std::string type;                ///< OpenVDB's type name of the grid, e.g. "Tree_float_5_4_3".
  std::int64_t active_voxels = 0;  ///< Active voxel count.
  double voxel_size = 0.0;         ///< Voxel size along x, world units.
  bool level_set = false;          ///< Tagged GRID_LEVEL_SET.
};

/// Lists the grids of a .vdb file. @throw InputError when OpenVDB cannot read it.
std::vector<VdbGridInfo> read_vdb_info(const std::filesystem::path& path);

/// Reads grid `name` at world points (values at the voxels containing them; components per
/// point = 1, or 3 for vector grids). @throw InputError for a missing file or grid.
std::vector<double> read_vdb_values(const std::filesystem::path& path, const std::string& name, const std::vector<Vec3>& world_points);

}  // namespace nlgeo
