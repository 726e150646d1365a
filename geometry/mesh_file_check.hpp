// Checks of a mesh file's bytes before assimp parses them.
//
// assimp 5.2 trusts what a file says about itself: it reserves memory for the counts a header
// declares (an OFF header of 30 bytes claiming 10⁹ vertices costs gigabytes before anything is
// read), reads a coordinate it cannot parse as 0 or skips it (so `v a b c` surfaces later as "vertex
// index out of range"), clamps out-of-range OFF face indices, stores coordinates in single
// precision (1e308 becomes infinity) and takes UTF-16 text for an empty file. These checks read
// the file the way each format is written and refuse such files with the real cause and the line.
#pragma once

#include <string>

namespace nlgeo {

/// Checks a mesh file and returns the bytes assimp should parse (a UTF-8 byte-order mark
/// removed, an ASCII STL's keywords in lower case; nothing else changed).
///
/// Every format: UTF-16/UTF-32 text is refused (save as UTF-8), and so is a text format holding
/// binary bytes. Per format:
///   - OFF and PLY: the counts the header declares must fit in the bytes that follow it (a vertex
///     needs at least 6 bytes as text, its properties' sizes in binary PLY), every coordinate
///     must be a finite number within single precision, every face index in range;
///   - OBJ: every `v` coordinate a finite number within single precision, every face, line or
///     point index a whole number naming a defined vertex (negative indices count back);
///   - STL: binary when its size is 84 + 50 n whatever its header says; otherwise ASCII, whose
///     `vertex` lines must hold three such numbers. Its keywords are read in any case ("SOLID",
///     "Facet Normal", "VERTEX", as some CAD exporters write them) and lowered for assimp.
/// Runs in one pass over the bytes, allocating nothing in proportion to declared counts.
///
/// @param bytes  the whole file.
/// @param format its extension, lower case without the dot: "stl", "obj", "ply" or "off".
/// @param name   the file, as messages name it.
/// @throw InputError naming the file, the line (text formats) or the counts, and the fix.
std::string checked_mesh_bytes(std::string bytes, const std::string& format, const std::string& name);

}  // namespace nlgeo
