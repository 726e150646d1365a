#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <ostream>
#include <set>
#include <sstream>
#include <string_view>

#include <nlgeo/geometry/atomic_file.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/vtk_writer.hpp>

namespace nlgeo {

namespace fs = std::filesystem;

namespace {

// ---- formatting --------------------------------------------------------------------------------

/// Shortest decimal that parses back to exactly `v`, so Origin/Spacing/timestep round-trip.
std::string format_double(double v) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), v);
  return std::string(buffer, result.ptr);
}

std::string xml_escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

const char* vtk_type_name(DenseArray::Kind kind) {
  switch (kind) {
    case DenseArray::Kind::Float64:
      return "Float64";
    case DenseArray::Kind::Float32:
      return "Float32";
    case DenseArray::Kind::Int32:
      return "Int32";
  }
  return "Float64";
}

std::size_t bytes_per_value(DenseArray::Kind kind) {
  switch (kind) {
    case DenseArray::Kind::Float64:
      return sizeof(double);
    case DenseArray::Kind::Float32:
      return sizeof(float);
    case DenseArray::Kind::Int32:
      return sizeof(std::int32_t);
  }
  return sizeof(double);
}

// ---- validation --------------------------------------------------------------------------------

void validate_grid(const fs::path& path, const UniformGrid& grid) {
  for (int axis = 0; axis < 3; ++axis) {
    if (grid.dims[static_cast<std::size_t>(axis)] < 1) {
      throw ParameterError("cannot write " + quoted(path) + ": grid dims[" + std::to_string(axis) +
                           "] = " + std::to_string(grid.dims[static_cast<std::size_t>(axis)]) + "; every axis needs at least 1 node");
    }
  }
  if (!(grid.spacing > 0.0) || !std::isfinite(grid.spacing)) {
    throw ParameterError("cannot write " + quoted(path) + ": grid spacing = " + format_double(grid.spacing) +
                         "; it must be positive and finite");
  }
  if (!all_finite(grid.origin)) {
    throw ParameterError("cannot write " + quoted(path) + ": grid origin (" + format_double(grid.origin[0]) + ", " +
                         format_double(grid.origin[1]) + ", " + format_double(grid.origin[2]) + ") is not finite");
  }
}

/// Checks that `value` survives storage as `kind` (NaN and inf are fine for floats).
void validate_value(const fs::path& path, const DenseArray& array, std::size_t index) {
  const double v = array.values[index];
  // Built only on failure: this runs once per value of every Float32/Int32 array.
  const auto where = [&] {
    return "cannot write " + quoted(path) + ": array '" + array.name + "' value " + format_double(v) + " at index " + std::to_string(index);
  };
  switch (array.kind) {
    case DenseArray::Kind::Float64:
      return;
    case DenseArray::Kind::Float32:
      if (std::isfinite(v) && std::fabs(v) > static_cast<double>(std::numeric_limits<float>::max())) {
        throw ParameterError(where() + " exceeds the Float32 range; store the array as Float64");
      }
      return;
    case DenseArray::Kind::Int32:
      if (!std::isfinite(v) || v != std::trunc(v) || v < static_cast<double>(std::numeric_limits<std::int32_t>::min()) ||
          v > static_cast<double>(std::numeric_limits<std::int32_t>::max())) {
        throw ParameterError(where() +
                             " is not a 32-bit integer; store the array as Float64 or "
                             "Float32");
      }
      return;
  }
}

/// Checks what a header needs of an array: a name not yet in `names` (which it joins), components >= 1.
void validate_array_description(const fs::path& path, const DenseArray& array, std::set<std::string>& names) {
  if (array.name.empty()) {
    throw ParameterError("cannot write " + quoted(path) +
                         ": an array has an empty name; every "
                         "array needs a name for ParaView to show it");
  }
  if (!names.insert(array.name).second) {
    throw ParameterError("cannot write " + quoted(path) + ": two arrays are named '" + array.name +
                         "'; array names must be unique within a file");
  }
  if (array.components < 1) {
    throw ParameterError("cannot write " + quoted(path) + ": array '" + array.name + "' has " + std::to_string(array.components) +
                         " components; it needs at least 1");
  }
}

void validate_arrays(const fs::path& path, const std::vector<DenseArray>& arrays, std::int64_t point_count, const std::string& point_word) {
  std::set<std::string> names;
  for (const DenseArray& array : arrays) {
    validate_array_description(path, array, names);
    const auto expected = static_cast<std::uint64_t>(point_count) * static_cast<std::uint64_t>(array.components);
    if (array.values.size() != expected) {
      throw ParameterError("cannot write " + quoted(path) + ": array '" + array.name + "' has " + std::to_string(array.values.size()) +
                           " values, expected " + std::to_string(expected) + " (" + std::to_string(point_count) + " " + point_word + " * " +
                           std::to_string(array.components) + " components)");
    }
    if (array.kind != DenseArray::Kind::Float64) {
      for (std::size_t i = 0; i < array.values.size(); ++i) validate_value(path, array, i);
    }
  }
}

/// As validate_arrays for a parallel header, which lists arrays but holds no values.
void validate_array_layout(const fs::path& path, const std::vector<DenseArray>& arrays) {
  std::set<std::string> names;
  for (const DenseArray& array : arrays) validate_array_description(path, array, names);
}

/// Checks that `what` (e.g. "piece 2") holds z-planes z_first..z_last of `grid`, at least one.
void validate_z_range(const fs::path& path, const UniformGrid& grid, int z_first, int z_last, const std::string& what) {
  const int z_max = grid.dims[2] - 1;
  if (z_first < 0 || z_last > z_max || z_first > z_last) {
    throw ParameterError("cannot write " + quoted(path) + ": " + what + " has z-planes " + std::to_string(z_first) + ".." +
                         std::to_string(z_last) + ", not a range inside the grid's z-planes 0.." + std::to_string(z_max) +
                         "; give 0 <= z_first <= z_last <= " + std::to_string(z_max));
  }
}

// ---- appended raw data -------------------------------------------------------------------------

/// Appends the bytes of `value` to `out` in little-endian order, whatever the host order.
template <class T>
void append_little_endian(std::vector<char>& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
  out.insert(out.end(), bytes, bytes + sizeof(T));
}

/// Writes one appended block: UInt64 byte count, then `count` values of type T from get(i).
/// Converts in chunks so a large grid never needs a second full-size copy.
template <class T, class Get>
void write_block(std::ostream& os, std::size_t count, Get get) {
  constexpr std::size_t chunk = 1 << 14;
  std::vector<char> header;
  append_little_endian(header, static_cast<std::uint64_t>(count * sizeof(T)));
  os.write(header.data(), static_cast<std::streamsize>(header.size()));
  std::vector<char> buffer(chunk * sizeof(T));  // filled in place: no per-value insert
  for (std::size_t begin = 0; begin < count; begin += chunk) {
    const std::size_t end = std::min(count, begin + chunk);
    char* at = buffer.data();
    for (std::size_t i = begin; i < end; ++i, at += sizeof(T)) {
      const T value = get(i);
      std::memcpy(at, &value, sizeof(T));
      if constexpr (std::endian::native == std::endian::big) std::reverse(at, at + sizeof(T));
    }
    os.write(buffer.data(), static_cast<std::streamsize>((end - begin) * sizeof(T)));
  }
}

void write_array_block(std::ostream& os, const DenseArray& array) {
  const std::vector<double>& v = array.values;
  switch (array.kind) {
    case DenseArray::Kind::Float64:
      write_block<double>(os, v.size(), [&](std::size_t i) { return v[i]; });
      return;
    case DenseArray::Kind::Float32:
      write_block<float>(os, v.size(), [&](std::size_t i) { return static_cast<float>(v[i]); });
      return;
    case DenseArray::Kind::Int32:
      write_block<std::int32_t>(os, v.size(), [&](std::size_t i) { return static_cast<std::int32_t>(v[i]); });
      return;
  }
}

/// Hands out appended-data offsets in the order blocks will be written.
class OffsetCounter {
 public:
  std::uint64_t take(std::uint64_t payload_bytes) {
    const std::uint64_t offset = next_;
    next_ += sizeof(std::uint64_t) + payload_bytes;
    return offset;
  }

 private:
  std::uint64_t next_ = 0;
};

std::string data_array_tag(const char* type, const std::string& name, int components, std::uint64_t offset) {
  return std::string("<DataArray type=\"") + type + "\" Name=\"" + xml_escape(name) + "\" NumberOfComponents=\"" +
         std::to_string(components) + "\" format=\"appended\" offset=\"" + std::to_string(offset) + "\"/>\n";
}

void write_point_data(std::ostream& xml, const std::vector<DenseArray>& arrays, OffsetCounter& offsets, const char* indent) {
  xml << indent << "<PointData>\n";
  for (const DenseArray& array : arrays) {
    const std::uint64_t offset = offsets.take(array.values.size() * bytes_per_value(array.kind));
    xml << indent << "  " << data_array_tag(vtk_type_name(array.kind), array.name, array.components, offset);
  }
  xml << indent << "</PointData>\n";
}

std::string vtk_file_open(const char* type) {
  return std::string("<?xml version=\"1.0\"?>\n<VTKFile type=\"") + type +
         "\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n";
}

void begin_appended_data(std::ostream& os) { os << "  <AppendedData encoding=\"raw\">\n   _"; }
void end_appended_data(std::ostream& os) { os << "\n  </AppendedData>\n</VTKFile>\n"; }

/// VTK extent "0 nx-1 0 ny-1 z_first z_last" of z-planes z_first..z_last of `grid`.
std::string z_slab_extent(const UniformGrid& grid, int z_first, int z_last) {
  return "0 " + std::to_string(grid.dims[0] - 1) + " 0 " + std::to_string(grid.dims[1] - 1) + " " + std::to_string(z_first) + " " +
         std::to_string(z_last);
}

/// Origin="x y z" Spacing="h h h" of `grid`, shared by ImageData and PImageData.
std::string origin_and_spacing(const UniformGrid& grid) {
  const std::string h = format_double(grid.spacing);
  return "Origin=\"" + format_double(grid.origin[0]) + ' ' + format_double(grid.origin[1]) + ' ' + format_double(grid.origin[2]) +
         "\" Spacing=\"" + h + ' ' + h + ' ' + h + "\"";
}

/// Writes z-planes z_first..z_last of a validated `grid` as one ImageData file, arrays already
/// validated over those nodes. WholeExtent and Piece Extent are both the slab, as in the piece
/// files of VTK's own vtkXMLPImageDataWriter: a reader opening the file alone sees just its planes
/// (with WholeExtent of the whole grid it would report the whole grid and fill the rest with junk).
void write_image_data(const fs::path& path, const UniformGrid& grid, int z_first, int z_last, const std::vector<DenseArray>& point_arrays) {
  const std::string extent = z_slab_extent(grid, z_first, z_last);
  std::ostringstream xml;
  xml << vtk_file_open("ImageData");
  xml << "  <ImageData WholeExtent=\"" << extent << "\" " << origin_and_spacing(grid) << ">\n";
  xml << "    <Piece Extent=\"" << extent << "\">\n";
  OffsetCounter offsets;
  write_point_data(xml, point_arrays, offsets, "      ");
  xml << "      <CellData>\n      </CellData>\n";
  xml << "    </Piece>\n  </ImageData>\n";

  AtomicFile file(path);
  std::ostream& os = file.stream();
  os << xml.str();
  begin_appended_data(os);
  for (const DenseArray& array : point_arrays) write_array_block(os, array);
  end_appended_data(os);
  file.commit();
}

// ---- headers naming other files ----------------------------------------------------------------

/// `file` as a header at `header` names it: a relative name as given (with '/' separators), an
/// absolute one rewritten relative to the header's directory.
std::string name_relative_to(const fs::path& header, const std::string& file) {
  fs::path name(file);
  if (name.is_absolute()) name = name.lexically_normal().lexically_relative(fs::absolute(header).parent_path().lexically_normal());
  return name.generic_string();
}

/// The piece files a parallel header names, relative to it; each non-empty and named once.
std::vector<std::string> piece_sources_relative_to(const fs::path& header, const std::vector<std::string>& sources) {
  std::vector<std::string> names;
  std::map<std::string, std::size_t> piece_of_name;
  for (std::size_t k = 0; k < sources.size(); ++k) {
    if (sources[k].empty()) {
      throw ParameterError("cannot write " + quoted(header) + ": piece " + std::to_string(k) +
                           " has an empty source; give its file name relative to the header's directory");
    }
    names.push_back(name_relative_to(header, sources[k]));
    const auto [at, inserted] = piece_of_name.emplace(names.back(), k);
    if (!inserted) {
      throw ParameterError("cannot write " + quoted(header) + ": pieces " + std::to_string(at->second) + " and " + std::to_string(k) +
                           " both name the file '" + names.back() + "'; each piece needs its own file");
    }
  }
  return names;
}

/// <PPointData> of a parallel header: one PDataArray per array (values not used).
void write_p_point_data(std::ostream& xml, const std::vector<DenseArray>& arrays, const char* indent) {
  xml << indent << "<PPointData>\n";
  for (const DenseArray& array : arrays) {
    xml << indent << "  <PDataArray type=\"" << vtk_type_name(array.kind) << "\" Name=\"" << xml_escape(array.name)
        << "\" NumberOfComponents=\"" << array.components << "\"/>\n";
  }
  xml << indent << "</PPointData>\n";
}

}  // namespace

void write_vti(const fs::path& path, const UniformGrid& grid, const std::vector<DenseArray>& point_arrays) {
  validate_grid(path, grid);
  validate_arrays(path, point_arrays, grid.node_count(), "nodes");
  write_image_data(path, grid, 0, grid.dims[2] - 1, point_arrays);
}

void write_vti_piece(const fs::path& path, const UniformGrid& whole, int z_first, int z_last, const std::vector<DenseArray>& arrays) {
  validate_grid(path, whole);
  validate_z_range(path, whole, z_first, z_last, "the piece");
  const std::int64_t node_count = static_cast<std::int64_t>(whole.dims[0]) * whole.dims[1] * (z_last - z_first + 1);
  validate_arrays(path, arrays, node_count, "nodes of z-planes " + std::to_string(z_first) + ".." + std::to_string(z_last));
  write_image_data(path, whole, z_first, z_last, arrays);
}

void write_pvti(const fs::path& path, const UniformGrid& whole, const std::vector<VtiPiece>& pieces,
                const std::vector<DenseArray>& array_layout) {
  validate_grid(path, whole);
  validate_array_layout(path, array_layout);
  if (pieces.empty()) {
    throw ParameterError("cannot write " + quoted(path) + ": no pieces; list one VtiPiece per file written by write_vti_piece");
  }
  std::vector<std::string> sources;
  for (const VtiPiece& piece : pieces) sources.push_back(piece.source);
  sources = piece_sources_relative_to(path, sources);

  const auto planes = [](const VtiPiece& piece) {
    return "z-planes " + std::to_string(piece.z_first) + ".." + std::to_string(piece.z_last);
  };
  for (std::size_t k = 0; k < pieces.size(); ++k) {
    validate_z_range(path, whole, pieces[k].z_first, pieces[k].z_last, "piece " + std::to_string(k));
  }
  if (pieces.front().z_first != 0) {
    throw ParameterError("cannot write " + quoted(path) + ": piece 0 (" + planes(pieces.front()) +
                         ") does not start at z-plane 0; the pieces must cover every plane of the grid, the first from plane 0");
  }
  for (std::size_t k = 1; k < pieces.size(); ++k) {
    const VtiPiece& before = pieces[k - 1];
    const VtiPiece& piece = pieces[k];
    if (piece.z_first == before.z_last) continue;
    std::string problem;
    if (piece.z_first == before.z_last + 1) {
      problem = "shares no plane with piece " + std::to_string(k - 1) + " (" + planes(before) +
                "), so VTK's reader finds no piece for the cells between planes " + std::to_string(before.z_last) + " and " +
                std::to_string(piece.z_first) + " and reads nothing";
    } else if (piece.z_first > before.z_last) {
      problem = "leaves z-planes " + std::to_string(before.z_last + 1) + ".." + std::to_string(piece.z_first - 1) + " after piece " +
                std::to_string(k - 1) + " (" + planes(before) + ") in no piece";
    } else {
      problem =
          "overlaps piece " + std::to_string(k - 1) + " (" + planes(before) + ") by more than one plane, or the pieces are out of order";
    }
    throw ParameterError("cannot write " + quoted(path) + ": piece " + std::to_string(k) + " (" + planes(piece) + ") " + problem +
                         "; list the pieces in increasing z, each starting on the plane where the one before ends (here z_first = " +
                         std::to_string(before.z_last) + ")");
  }
  const int z_max = whole.dims[2] - 1;
  if (pieces.back().z_last != z_max) {
    throw ParameterError("cannot write " + quoted(path) + ": the last piece (" + std::to_string(pieces.size() - 1) + ", " +
                         planes(pieces.back()) + ") ends before the grid's last z-plane " + std::to_string(z_max) +
                         "; the pieces must cover every plane of the grid");
  }

  std::ostringstream xml;
  xml << vtk_file_open("PImageData");
  xml << "  <PImageData WholeExtent=\"" << z_slab_extent(whole, 0, z_max) << "\" GhostLevel=\"0\" " << origin_and_spacing(whole) << ">\n";
  write_p_point_data(xml, array_layout, "    ");
  for (std::size_t k = 0; k < pieces.size(); ++k) {
    xml << "    <Piece Extent=\"" << z_slab_extent(whole, pieces[k].z_first, pieces[k].z_last) << "\" Source=\"" << xml_escape(sources[k])
        << "\"/>\n";
  }
  xml << "  </PImageData>\n</VTKFile>\n";

  AtomicFile out(path);
  out.stream() << xml.str();
  out.commit();
}

void write_vti(const fs::path& path, const ActiveSet& active, const std::vector<GridField>& fields, const std::vector<double>& fill) {
  if (fill.size() != fields.size()) {
    throw ParameterError("cannot write " + quoted(path) + ": " + std::to_string(fields.size()) + " fields but " +
                         std::to_string(fill.size()) + " fill values; give one fill value per field");
  }
  validate_grid(path, active.grid);
  const std::int64_t node_count = active.grid.node_count();
  for (std::size_t a = 0; a < active.size(); ++a) {
    if (active.nodes[a] < 0 || active.nodes[a] >= node_count) {
      throw ParameterError("cannot write " + quoted(path) + ": active node " + std::to_string(a) + " has linear index " +
                           std::to_string(active.nodes[a]) + ", outside the grid of " + std::to_string(node_count) + " nodes");
    }
  }
  std::vector<DenseArray> arrays;
  arrays.reserve(fields.size());
  for (std::size_t f = 0; f < fields.size(); ++f) {
    const GridField& field = fields[f];
    if (field.components < 1) {
      throw ParameterError("cannot write " + quoted(path) + ": field '" + field.name + "' has " + std::to_string(field.components) +
                           " components; it needs at least 1");
    }
    const std::size_t expected = active.size() * static_cast<std::size_t>(field.components);
    if (field.values.size() != expected) {
      throw ParameterError("cannot write " + quoted(path) + ": field '" + field.name + "' has " + std::to_string(field.values.size()) +
                           " values, expected " + std::to_string(expected) + " (" + std::to_string(active.size()) + " active nodes * " +
                           std::to_string(field.components) + " components)");
    }
    arrays.push_back(DenseArray{
        .name = field.name,
        .components = field.components,
        .values = expand_to_dense(active, field, fill[f]),
        .kind = field.single_precision ? DenseArray::Kind::Float32 : DenseArray::Kind::Float64,
    });
  }
  write_vti(path, active.grid, arrays);
}

void write_vtp_points(const fs::path& path, const std::vector<Vec3>& points, const std::vector<DenseArray>& point_arrays) {
  for (std::size_t p = 0; p < points.size(); ++p) {
    if (!all_finite(points[p])) {
      throw ParameterError("cannot write " + quoted(path) + ": point " + std::to_string(p) + " (" + format_double(points[p][0]) + ", " +
                           format_double(points[p][1]) + ", " + format_double(points[p][2]) + ") is not finite");
    }
  }
  const auto point_count = static_cast<std::int64_t>(points.size());
  validate_arrays(path, point_arrays, point_count, "points");

  const std::string n = std::to_string(points.size());
  std::ostringstream xml;
  xml << vtk_file_open("PolyData");
  xml << "  <PolyData>\n";
  xml << "    <Piece NumberOfPoints=\"" << n << "\" NumberOfVerts=\"" << n
      << "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
  // Block order: point arrays, Points, connectivity, offsets — the order they are written below.
  OffsetCounter offsets;
  write_point_data(xml, point_arrays, offsets, "      ");
  xml << "      <CellData>\n      </CellData>\n";
  xml << "      <Points>\n        " << data_array_tag("Float64", "Points", 3, offsets.take(points.size() * 3 * sizeof(double)))
      << "      </Points>\n";
  const std::uint64_t index_bytes = points.size() * sizeof(std::int64_t);
  xml << "      <Verts>\n        " << data_array_tag("Int64", "connectivity", 1, offsets.take(index_bytes)) << "        "
      << data_array_tag("Int64", "offsets", 1, offsets.take(index_bytes)) << "      </Verts>\n";
  xml << "    </Piece>\n  </PolyData>\n";

  AtomicFile file(path);
  std::ostream& os = file.stream();
  os << xml.str();
  begin_appended_data(os);
  for (const DenseArray& array : point_arrays) write_array_block(os, array);
  write_block<double>(os, points.size() * 3, [&](std::size_t i) { return points[i / 3][i % 3]; });
  // Vertex cell c holds point c; VTK XML offsets are the end of each cell, without a leading 0.
  write_block<std::int64_t>(os, points.size(), [](std::size_t i) { return static_cast<std::int64_t>(i); });
  write_block<std::int64_t>(os, points.size(), [](std::size_t i) { return static_cast<std::int64_t>(i + 1); });
  end_appended_data(os);
  file.commit();
}

void write_pvtp(const fs::path& path, const std::vector<std::string>& piece_sources, const std::vector<DenseArray>& array_layout) {
  validate_array_layout(path, array_layout);
  if (piece_sources.empty()) {
    throw ParameterError("cannot write " + quoted(path) + ": no pieces; list one file per piece written by write_vtp_points");
  }
  const std::vector<std::string> sources = piece_sources_relative_to(path, piece_sources);

  std::ostringstream xml;
  xml << vtk_file_open("PPolyData");
  xml << "  <PPolyData GhostLevel=\"0\">\n";
  write_p_point_data(xml, array_layout, "    ");
  // As write_vtp_points stores them.
  xml << "    <PPoints>\n      <PDataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\"/>\n    </PPoints>\n";
  for (const std::string& source : sources) xml << "    <Piece Source=\"" << xml_escape(source) << "\"/>\n";
  xml << "  </PPolyData>\n</VTKFile>\n";

  AtomicFile out(path);
  out.stream() << xml.str();
  out.commit();
}

void write_pvd(const fs::path& path, const std::vector<std::pair<double, std::string>>& time_and_file) {
  std::ostringstream xml;
  xml << "<?xml version=\"1.0\"?>\n"
         "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
         "  <Collection>\n";
  for (std::size_t i = 0; i < time_and_file.size(); ++i) {
    const auto& [time, file] = time_and_file[i];
    if (!std::isfinite(time)) {
      throw ParameterError("cannot write " + quoted(path) + ": entry " + std::to_string(i) + " has time " + format_double(time) +
                           "; times must be finite");
    }
    if (file.empty()) {
      throw ParameterError("cannot write " + quoted(path) + ": entry " + std::to_string(i) + " has an empty file name");
    }
    xml << "    <DataSet timestep=\"" << format_double(time) << "\" group=\"\" part=\"0\" file=\""
        << xml_escape(name_relative_to(path, file)) << "\"/>\n";
  }
  xml << "  </Collection>\n</VTKFile>\n";

  AtomicFile out(path);
  out.stream() << xml.str();
  out.commit();
}

}  // namespace nlgeo
