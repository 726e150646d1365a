// Small helpers shared by the test suites: where the bundled meshes are, and raw file bytes.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace nlgeo_test {

/// A mesh of data/meshes/ (NLGEO_SOURCE_DIR is set by tests/CMakeLists.txt).
inline std::filesystem::path bundled(const std::string& name) {
  return std::filesystem::path(NLGEO_SOURCE_DIR) / "data" / "meshes" / name;
}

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

}  // namespace nlgeo_test
