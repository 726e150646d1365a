// Small helpers shared by the test suites: where the bundled meshes are, and raw file bytes.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlgeo/geometry/triangle_mesh.hpp>

namespace nlgeo_test {

/// The 12 outward triangles of a box over its corners k = x + 2y + 4z (bit set: the max side).
inline constexpr int kBoxTriangles[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                                             {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};

/// Concatenates meshes into one (one region "surface"), keeping each as its own component.
inline nlgeo::TriangleMesh merge(const std::vector<nlgeo::TriangleMesh>& parts) {
  nlgeo::TriangleMesh out;
  out.region_names = {"surface"};
  for (const nlgeo::TriangleMesh& p : parts) {
    const int offset = static_cast<int>(out.vertices.size());
    out.vertices.insert(out.vertices.end(), p.vertices.begin(), p.vertices.end());
    for (const auto& tri : p.triangles) {
      out.triangles.push_back({tri[0] + offset, tri[1] + offset, tri[2] + offset});
      out.triangle_region.push_back(0);
    }
  }
  return out;
}

/// An OBJ of axis-aligned boxes {x0, y0, z0, x1, y1, z1}, each closed and outward-oriented.
inline std::string boxes_obj(const std::vector<std::array<double, 6>>& boxes) {
  std::string obj;
  int base = 0;
  for (const auto& b : boxes) {
    for (int k = 0; k < 8; ++k)
      obj += "v " + std::to_string(k & 1 ? b[3] : b[0]) + " " + std::to_string(k & 2 ? b[4] : b[1]) + " " +
             std::to_string(k & 4 ? b[5] : b[2]) + "\n";
    for (const auto& t : kBoxTriangles)
      obj += "f " + std::to_string(base + t[0] + 1) + " " + std::to_string(base + t[1] + 1) + " " + std::to_string(base + t[2] + 1) + "\n";
    base += 8;
  }
  return obj;
}

/// A mesh of data/meshes/ (NLGEO_SOURCE_DIR is set by tests/CMakeLists.txt).
inline std::filesystem::path bundled(const std::string& name) { return std::filesystem::path(NLGEO_SOURCE_DIR) / "data" / "meshes" / name; }

/// The whole file as bytes (empty when it cannot be read).
inline std::string read_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

/// Writes bytes exactly; fails the current test when the file cannot be written.
inline void write_bytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  ASSERT_TRUE(out.good()) << "could not write test file " << path;
}

/// Single-quoted for /bin/sh.
inline std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

inline std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

/// Names of every entry in `dir` (hidden temporaries included); empty when dir does not exist.
inline std::vector<std::string> listing(const std::filesystem::path& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) names.push_back(entry.path().filename().string());
  return names;
}

inline std::string joined(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += "'" + n + "' ";
  return s;
}

/// Exit code and both streams of one nlgeo run.
struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

#ifdef NLGEO_BINARY
/// Runs the nlgeo executable with `args` (each shell-quoted) from directory `cwd`, capturing both
/// streams, behind `launcher` when given (e.g. {"mpirun", "-n", "2"}). Exit code 1000 means killed
/// by a signal.
inline RunResult run_nlgeo(const std::filesystem::path& cwd, const std::vector<std::string>& args,
                           const std::vector<std::string>& launcher = {}) {
  std::string command;
  for (const std::string& a : launcher) command += shell_quote(a) + " ";
  command += shell_quote(NLGEO_BINARY);
  for (const std::string& a : args) command += " " + shell_quote(a);
  static std::atomic<int> counter{0};
  const std::string tag = std::to_string(::getpid()) + "-" + std::to_string(counter.fetch_add(1));
  const std::filesystem::path out_file = std::filesystem::temp_directory_path() / ("nlgeo-stdout-" + tag);
  const std::filesystem::path err_file = std::filesystem::temp_directory_path() / ("nlgeo-stderr-" + tag);
  command =
      "cd " + shell_quote(cwd.string()) + " && " + command + " >" + shell_quote(out_file.string()) + " 2>" + shell_quote(err_file.string());
  const int status = std::system(command.c_str());
  RunResult r;
  r.exit_code = status != -1 && WIFEXITED(status) ? WEXITSTATUS(status) : 1000;
  r.out = read_bytes(out_file);
  r.err = read_bytes(err_file);
  std::filesystem::remove(out_file);
  std::filesystem::remove(err_file);
  return r;
}
#endif

#ifdef NLGEO_SOURCE_DIR
/// A number of tests/read_vtk.py's output: JSON numbers, or the strings "NaN", "Infinity" and
/// "-Infinity" it writes for non-finite values (standard JSON has none).
inline double json_number(const nlohmann::json& v) {
  if (v.is_number()) return v.get<double>();
  if (v == "NaN") return std::numeric_limits<double>::quiet_NaN();
  if (v == "Infinity") return std::numeric_limits<double>::infinity();
  if (v == "-Infinity") return -std::numeric_limits<double>::infinity();
  throw std::runtime_error("not a number in read_vtk.py's output: " + v.dump());
}

/// A JSON array of such numbers.
inline std::vector<double> json_numbers(const nlohmann::json& array) {
  if (!array.is_array()) throw std::runtime_error("not an array in read_vtk.py's output: " + array.dump());
  std::vector<double> out;
  out.reserve(array.size());
  for (const nlohmann::json& v : array) out.push_back(json_number(v));
  return out;
}

/// What VTK's own reader finds in `file` (tests/read_vtk.py through Debian's /usr/bin/python3 with
/// python3-vtk9): the dataset and `array`, with the values at the flat `indices` (read numbers with
/// json_number). @throw std::runtime_error when the reader fails.
inline nlohmann::json read_vtk(const std::filesystem::path& file, const std::string& array, const std::vector<std::int64_t>& indices = {}) {
  std::string list;
  for (std::size_t i = 0; i < indices.size(); ++i) list += (i ? "," : "") + std::to_string(indices[i]);
  const std::string command = "/usr/bin/python3 " + shell_quote(std::string(NLGEO_SOURCE_DIR) + "/tests/read_vtk.py") + " " +
                              shell_quote(file.string()) + " " + shell_quote(array) + (list.empty() ? "" : " " + list) + " 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) throw std::runtime_error("popen failed: " + command);
  std::string out;
  char buffer[4096];
  while (std::fgets(buffer, sizeof buffer, pipe)) out += buffer;
  if (::pclose(pipe) != 0) throw std::runtime_error("read_vtk.py failed on " + file.string() + ": " + out);
  return nlohmann::json::parse(out);
}
#endif

/// A fresh directory under the system temp dir ("nlgeo-test-<tag>-<pid>-<n>"), removed with
/// everything in it at scope exit.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    static std::atomic<int> counter{0};
    path_ = std::filesystem::temp_directory_path() /
            ("nlgeo-test-" + tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter.fetch_add(1)));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  /// Writes `bytes` verbatim to `name` inside the directory and returns its path.
  std::filesystem::path write(const std::string& name, const std::string& bytes) const {
    const std::filesystem::path p = path_ / name;
    write_bytes(p, bytes);
    return p;
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace nlgeo_test
