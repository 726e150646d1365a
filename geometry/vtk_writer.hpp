// VTK XML output (ImageData .vti, PolyData point sets .vtp, .pvd time collections) for ParaView.
//
// Data files use binary appended data: `<AppendedData encoding="raw">`, header_type="UInt64",
// byte_order="LittleEndian"; every array's block is a UInt64 byte count followed by the raw
// little-endian values. Every file is written through AtomicFile, so a failed write leaves no
// partial output and keeps a previous file of the same name.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "geometry/uniform_grid.hpp"
#include "geometry/vec3.hpp"

namespace nlgeo {

/// A named array with one tuple of `components` values per point, ready for writing.
struct DenseArray {
  /// How the values are stored in the file. Values are always held as double in memory.
  enum class Kind {
    Float64,  ///< exact
    Float32,  ///< rounded to nearest float; finite values beyond float range are rejected
    Int32,    ///< for integer-valued fields (region id, flags); non-integers are rejected
  };

  /// Array name shown in ParaView; non-empty and unique within one file.
  std::string name;
  /// Values per point: 1 scalar, 3 vector, 9 tensor. At least 1.
  int components = 1;
  /// point_count * components values, point-major (all components of point 0 first); for
  /// ImageData points are in grid order, x fastest (UniformGrid::linear_index).
  std::vector<double> values;
  /// Storage type in the file. Default Float64.
  Kind kind = Kind::Float64;
};

/// Writes a uniform grid and its point arrays as VTK ImageData (.vti).
///
/// The file has WholeExtent "0 nx-1 0 ny-1 0 nz-1", Origin = grid.origin and Spacing "h h h"
/// (world units); 1D and 2D grids are written with their unused axes of extent 0.
///
/// @param path          output file, conventionally ending in ".vti"; its directory must exist.
/// @param grid          the grid; dims >= 1 per axis, spacing > 0 and finite, origin finite.
/// @param point_arrays  arrays over all grid nodes, each of grid.node_count() * components values
///                      in grid order (x fastest). May be empty (geometry only).
/// @throw ParameterError when the grid is invalid or an array has an empty or duplicate name,
///        components < 1, the wrong number of values (the message names the array and both
///        counts), or a value its Kind cannot store. Nothing is written in that case.
/// @throw OutputError when the file cannot be created or written (path and reason in the message).
void write_vti(const std::filesystem::path& path, const UniformGrid& grid, const std::vector<DenseArray>& point_arrays);

/// Writes sparse fields over an ActiveSet as dense VTK ImageData (.vti) on active.grid.
///
/// Each field is expanded with expand_to_dense; inactive nodes get that field's fill value (NaN
/// is allowed and shows as "no value" in ParaView). GridField::single_precision selects Float32,
/// otherwise Float64. For Int32 output expand to DenseArray and use the overload above.
///
/// @param path    output file, conventionally ending in ".vti"; its directory must exist.
/// @param active  the grid and its active nodes (linear indices inside the grid).
/// @param fields  fields over the active nodes, each of active.size() * components values.
/// @param fill    one value per field (fill.size() == fields.size()) for the inactive nodes.
/// @throw ParameterError when fill.size() != fields.size(), a field has the wrong number of
///        values, an active node lies outside the grid, or for any reason of the overload above.
/// @throw OutputError when the file cannot be created or written.
void write_vti(const std::filesystem::path& path, const ActiveSet& active, const std::vector<GridField>& fields,
               const std::vector<double>& fill);

/// Writes points and their arrays as VTK PolyData (.vtp) with one vertex cell per point, so
/// ParaView renders them without a Glyph filter. Points are stored as Float64 (world space).
///
/// @param path          output file, conventionally ending in ".vtp"; its directory must exist.
/// @param points        #P world-space positions; every coordinate finite. May be empty.
/// @param point_arrays  arrays of #P * components values, in the order of `points`.
/// @throw ParameterError when a point is not finite or for any array reason of write_vti.
/// @throw OutputError when the file cannot be created or written.
void write_vtp_points(const std::filesystem::path& path, const std::vector<Vec3>& points, const std::vector<DenseArray>& point_arrays);

/// Writes a ParaView collection (.pvd, ASCII XML) listing data files by time.
///
/// @param path           output file, conventionally ending in ".pvd"; its directory must exist.
/// @param time_and_file  (time, file) pairs in the order to list them; time is the simulation
///                       time (finite). A relative file name is relative to the .pvd's directory
///                       and written as given (with '/' separators); an absolute one is rewritten
///                       relative to that directory. The files need not exist yet.
/// @throw ParameterError when a time is not finite or a file name is empty.
/// @throw OutputError when the file cannot be created or written.
void write_pvd(const std::filesystem::path& path, const std::vector<std::pair<double, std::string>>& time_and_file);

}  // namespace nlgeo
