#include <fstream>
#include <sstream>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/input_file.hpp>

namespace nlgeo {

std::string file_kind(const std::filesystem::file_status& status) {
  namespace fs = std::filesystem;
  switch (status.type()) {
    case fs::file_type::regular:
      return "a regular file";
    case fs::file_type::directory:
      return "a directory";
    case fs::file_type::fifo:
      return "a FIFO (named pipe)";
    case fs::file_type::character:
      return "a character device";
    case fs::file_type::block:
      return "a block device";
    case fs::file_type::socket:
      return "a socket";
    default:
      return "not a file";
  }
}

std::string read_input_file(const std::filesystem::path& path, const std::string& what, const std::string& fix) {
  namespace fs = std::filesystem;
  const std::string named = what + " '" + path.string() + "'";
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);  // follows symbolic links
  if (status.type() == fs::file_type::not_found || (ec && !fs::exists(status))) throw InputError(named + " does not exist; check the path");
  if (status.type() != fs::file_type::regular) throw InputError(named + " is " + file_kind(status) + ", not a regular file; " + fix);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open " + named + ": permission denied or unreadable; check the path and its permissions");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw InputError("cannot read " + named + ": the read failed; check the file");
  return buffer.str();
}

}  // namespace nlgeo
