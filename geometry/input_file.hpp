// Reading an input file whole, after checking that it is one: a path that names a directory, a
// device (/dev/zero, a terminal), a FIFO or a socket is refused before anything reads from it, so
// a read never blocks forever or fills memory from an endless stream.
#pragma once

#include <filesystem>
#include <string>

namespace nlgeo {

/// The contents of the regular file at `path` (symbolic links are followed).
/// @param path  the file; relative paths resolve against the current directory
/// @param what  what the file is, as messages name it ("mesh file", "scene file")
/// @param fix   what to give instead, ending the message ("give the path of an STL, OBJ, PLY or OFF file")
/// @throw InputError when the path does not exist, is not a regular file (naming its kind: a
///        directory, a character device, a FIFO, ...) or cannot be opened or read.
std::string read_input_file(const std::filesystem::path& path, const std::string& what, const std::string& fix);

/// What kind of file `status` describes, as a message names it: "a directory", "a FIFO (named pipe)",
/// "a character device", "a block device", "a socket", "a regular file", or "not a file".
std::string file_kind(const std::filesystem::file_status& status);

}  // namespace nlgeo
