// VTK XML output (ImageData .vti, PolyData point sets .vtp, their parallel headers .pvti and .pvtp,
// .pvd time collections) for ParaView.
//
// Data files use binary appended data: `<AppendedData encoding="raw">`, header_type="UInt64",
// byte_order="LittleEndian"; every array's block is a UInt64 byte count followed by the raw
// little-endian values. Parallel headers and collections are ASCII XML that only name data files.
// Every file is written through AtomicFile, so a failed write leaves no partial output and keeps a
// previous file of the same name.
//
// Parallel output (MPI, one piece file per rank): every rank writes its piece with
// write_vti_piece or write_vtp_points, and one rank writes the header (write_pvti, write_pvtp)
// that ParaView opens as ONE dataset. The header is not checked against the piece files, which
// need not exist yet: its array layout must list the arrays the pieces hold, with the same names,
// components and kinds.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <nlgeo/geometry/uniform_grid.hpp>
#include <nlgeo/geometry/vec3.hpp>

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

/// Writes z-planes z_first..z_last (inclusive) of a uniform grid as one piece of a parallel
/// ImageData dataset (.vti), for write_pvti to list.
///
/// The file has Origin and Spacing of the whole grid and WholeExtent = Piece Extent =
/// "0 nx-1 0 ny-1 z_first z_last", as the piece files of VTK's vtkXMLPImageDataWriter: opened
/// alone it shows just its planes, in the right place. With z_first = 0 and z_last = nz-1 the
/// file is byte-identical to write_vti's.
///
/// @param path     output file, conventionally ending in ".vti"; its directory must exist.
/// @param whole    the whole grid (all ranks'); requirements as for write_vti.
/// @param z_first  first z-plane of the piece, 0 <= z_first <= z_last.
/// @param z_last   last z-plane of the piece, z_last <= whole.dims[2] - 1. Adjacent pieces of
///                 one dataset share a plane (see write_pvti): a rank owning planes a..b writes
///                 a..b+1 unless it holds the last plane.
/// @param arrays   arrays over the piece's nodes only, each of nx * ny * (z_last - z_first + 1) *
///                 components values in grid order (x fastest, starting at node (0, 0, z_first)).
/// @throw ParameterError when the grid is invalid, z_first..z_last is not a non-empty range of
///        the grid's z-planes, or for any array reason of write_vti. Nothing is written then.
/// @throw OutputError when the file cannot be created or written.
void write_vti_piece(const std::filesystem::path& path, const UniformGrid& whole, int z_first, int z_last,
                     const std::vector<DenseArray>& arrays);

/// One piece file of a parallel ImageData dataset, as listed by write_pvti.
struct VtiPiece {
  /// First z-plane of the whole grid held by the piece.
  int z_first = 0;
  /// Last z-plane (inclusive) of the whole grid held by the piece.
  int z_last = 0;
  /// The piece's file name relative to the .pvti's directory, with '/' separators (an absolute
  /// name is rewritten relative to that directory). Non-empty; the file need not exist yet.
  std::string source;
};

/// Writes the header (.pvti, ASCII XML) of an ImageData dataset stored as z-slab pieces written
/// by write_vti_piece; ParaView opens it as one dataset of the whole grid.
///
/// The file has PImageData WholeExtent "0 nx-1 0 ny-1 0 nz-1", GhostLevel="0", the grid's Origin
/// and Spacing, one PDataArray per layout array (type from its Kind, NumberOfComponents, Name)
/// and one `<Piece Extent Source>` per piece.
///
/// Pieces must be listed in increasing z, the first starting at plane 0, the last ending at plane
/// nz-1, and each starting on the plane where the one before it ends (z_first of piece k+1 ==
/// z_last of piece k), as vtkXMLPImageDataWriter's own pieces do. This shared plane is required,
/// not a convention: VTK's reader takes the pieces as covering the cells between their planes,
/// and pieces that merely abut (k ends at 3, k+1 starts at 4) leave the cells between planes 3
/// and 4 in no piece, so the reader reports "No available piece provides data" and reads
/// nothing. A piece of one plane (z_first == z_last) is allowed: a last rank owning only the
/// last plane writes it alone. Overlaps of more than one plane are rejected although VTK reads
/// them: those planes would be stored twice, and which copy ParaView shows is unspecified.
///
/// @param path          output file, conventionally ending in ".pvti"; its directory must exist.
/// @param whole         the whole grid; requirements as for write_vti.
/// @param pieces        the pieces, as above; non-empty, sources distinct.
/// @param array_layout  the point arrays every piece holds; ParaView reads only the arrays listed.
///                      Only name, components and kind are used; values are ignored (a rank may
///                      pass its own piece's arrays, or arrays with no values). May be empty.
/// @throw ParameterError when the grid is invalid, pieces is empty, a source is empty or named
///        twice, a piece lies outside the grid, the pieces are out of order, leave a plane
///        uncovered or do not share one plane with their neighbour, or a layout array has an
///        empty or duplicate name or components < 1. Nothing is written in that case.
/// @throw OutputError when the file cannot be created or written.
void write_pvti(const std::filesystem::path& path, const UniformGrid& whole, const std::vector<VtiPiece>& pieces,
                const std::vector<DenseArray>& array_layout);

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
/// @param points        \#P world-space positions; every coordinate finite. May be empty.
/// @param point_arrays  arrays of \#P * components values, in the order of `points`.
/// @throw ParameterError when a point is not finite or for any array reason of write_vti.
/// @throw OutputError when the file cannot be created or written.
void write_vtp_points(const std::filesystem::path& path, const std::vector<Vec3>& points, const std::vector<DenseArray>& point_arrays);

/// Writes the header (.pvtp, ASCII XML) of a PolyData point set stored as pieces written by
/// write_vtp_points; ParaView opens it as one point set holding every piece's points in the
/// order listed (pieces of no points are fine).
///
/// The file has PPolyData GhostLevel="0", PPoints of Float64 with 3 components (as
/// write_vtp_points stores them), one PDataArray per layout array and one `<Piece Source>` per
/// piece.
///
/// @param path           output file, conventionally ending in ".pvtp"; its directory must exist.
/// @param piece_sources  the piece files, relative to the .pvtp's directory with '/' separators
///                       (an absolute name is rewritten relative to it); non-empty, each name
///                       non-empty and distinct. The files need not exist yet.
/// @param array_layout   the point arrays every piece holds; only name, components and kind are
///                       used, values are ignored. May be empty.
/// @throw ParameterError when piece_sources is empty, a source is empty or named twice, or a
///        layout array has an empty or duplicate name or components < 1. Nothing is written then.
/// @throw OutputError when the file cannot be created or written.
void write_pvtp(const std::filesystem::path& path, const std::vector<std::string>& piece_sources,
                const std::vector<DenseArray>& array_layout);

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
