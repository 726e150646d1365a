// Loading surface meshes (STL ASCII/binary, OBJ, PLY, OFF) into a TriangleMesh.
#pragma once

#include <filesystem>
#include <string>

#include <nlgeo/geometry/triangle_mesh.hpp>

namespace nlgeo {

/// How a mesh file is turned into world coordinates: x_world = scale * x_file + translate.
struct MeshLoadOptions {
  /// Multiplies file coordinates (e.g. 0.001 for a part written in mm, solved in m). Must be > 0.
  double scale = 1.0;
  /// Added after scaling, world units.
  Vec3 translate{0.0, 0.0, 0.0};
  /// Merge vertices with bit-identical coordinates (needed for STL and split-normal exports,
  /// which store one vertex per corner). Welding is exact, never by tolerance.
  bool weld = true;
};

/// Loads a surface mesh through assimp, fan-triangulating polygons and keeping each mesh group,
/// STL solid or material as a named boundary region.
///
/// The file is checked before and after assimp sees it, because assimp 5.2 accepts some broken
/// files silently (docs/design.md section 9): binary STL sizes must equal 84 + 50 n, a UTF-8 byte-order
/// mark is stripped, every coordinate must be finite, every index in range, and at least one
/// triangle must have non-zero area. Points and line primitives are ignored.
///
/// @param path    mesh file; format from its content and extension (stl, obj, ply, off).
/// @param options unit scale and translation.
/// @return the mesh in world coordinates, triangles in file order within each region.
/// @throw InputError when the file is missing, a directory, empty, truncated, not a mesh, or holds
///        non-finite coordinates or only zero-area faces; the message names the file and the fix.
/// @throw ParameterError when options.scale is not a positive finite number.
TriangleMesh load_mesh(const std::filesystem::path& path, const MeshLoadOptions& options = {});

/// As load_mesh, from the file's bytes in memory (the entry the fuzz tests drive).
/// @param bytes  the whole file.
/// @param format its extension without the dot, lower case: "stl", "obj", "ply" or "off".
/// @param name   stands for the file in messages.
/// @param options unit scale and translation, as for load_mesh.
/// @return the mesh in world coordinates, as load_mesh returns it.
/// @throw InputError as load_mesh, and for an empty `bytes` or a `format` other than the four.
/// @throw ParameterError as load_mesh.
TriangleMesh load_mesh_from_memory(std::string bytes, const std::string& format, const std::string& name,
                                   const MeshLoadOptions& options = {});

/// Writes a mesh through assimp's exporters, by extension: .obj (one group per region), .stl
/// (binary) or .ply (binary). Written to a temporary sibling and renamed when complete.
/// @throw ParameterError for another extension; OutputError when the file cannot be written.
void save_mesh(const std::filesystem::path& path, const TriangleMesh& mesh);

}  // namespace nlgeo
