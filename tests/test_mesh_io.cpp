// load_mesh on every bundled format, checked against the published properties in
// data/meshes/README.md and against brute-force readers of the raw files; then the bad-input
// contract of docs/design.md section 8 (each broken file throws a typed error naming the file and a fix)
// and the assimp traps of section 9 (binary STL with a "solid" header, truncated binaries, BOMs,
// NaN/inf coordinates, zero-area faces).
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/mesh_io.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>

#include "tests/test_support.hpp"

namespace nlgeo {
namespace {

namespace fs = std::filesystem;

using nlgeo_test::bundled;
using nlgeo_test::read_bytes;
using nlgeo_test::write_bytes;

/// A fresh scratch directory for this suite's generated files.
class TempDir : public nlgeo_test::TempDir {
 public:
  TempDir() : nlgeo_test::TempDir("mesh-io") {}
};

// ---- Brute-force readers of the raw files (the oracle for coordinates) -------------------------

using Corner = std::array<float, 3>;

/// Every triangle of a binary STL as 3 float corners, read straight from the bytes.
std::vector<std::array<Corner, 3>> read_binary_stl(const std::string& bytes) {
  std::uint32_t count = 0;
  std::memcpy(&count, bytes.data() + 80, 4);
  std::vector<std::array<Corner, 3>> tris(count);
  for (std::uint32_t t = 0; t < count; ++t) {
    const char* rec = bytes.data() + 84 + 50 * static_cast<std::size_t>(t);
    for (std::size_t c = 0; c < 3; ++c) std::memcpy(tris[t][c].data(), rec + 12 + 12 * c, 12);
  }
  return tris;
}

/// The "v x y z" lines of an OBJ, parsed as float like the file's writer meant them.
std::vector<Corner> read_obj_vertices(const fs::path& path) {
  std::ifstream in(path);
  std::vector<Corner> v;
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("v ", 0) != 0) continue;
    std::istringstream s(line.substr(2));
    double x = 0, y = 0, z = 0;
    s >> x >> y >> z;
    v.push_back({static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)});
  }
  return v;
}

/// Vertices of the binary little-endian PLY bob_small.ply (float x y z, nothing else per vertex).
std::vector<Corner> read_binary_ply_vertices(const std::string& bytes) {
  const std::size_t header_end = bytes.find("end_header\n") + std::strlen("end_header\n");
  const std::size_t pos = bytes.find("element vertex ");
  const int n = std::stoi(bytes.substr(pos + std::strlen("element vertex ")));
  std::vector<Corner> v(static_cast<std::size_t>(n));
  for (std::size_t i = 0; i < v.size(); ++i) std::memcpy(v[i].data(), bytes.data() + header_end + 12 * i, 12);
  return v;
}

BoundingBox box_of(const std::vector<Corner>& points) {
  BoundingBox b;
  for (std::size_t k = 0; k < 3; ++k) {
    b.min[k] = std::numeric_limits<double>::infinity();
    b.max[k] = -std::numeric_limits<double>::infinity();
  }
  for (const Corner& p : points)
    for (std::size_t k = 0; k < 3; ++k) {
      b.min[k] = std::min(b.min[k], static_cast<double>(p[k]));
      b.max[k] = std::max(b.max[k], static_cast<double>(p[k]));
    }
  return b;
}

void expect_same_box(const BoundingBox& actual, const BoundingBox& expected) {
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(actual.min[k], expected.min[k]) << "min, axis " << k;
    EXPECT_EQ(actual.max[k], expected.max[k]) << "max, axis " << k;
  }
}

/// Number of distinct positions among `points` (the exact weld the loader promises).
std::size_t distinct_positions(const std::vector<Corner>& points) {
  std::set<std::tuple<float, float, float>> unique;
  for (const Corner& p : points) unique.insert({p[0], p[1], p[2]});
  return unique.size();
}

int triangles_in_region(const TriangleMesh& mesh, const std::string& name) {
  const auto it = std::find(mesh.region_names.begin(), mesh.region_names.end(), name);
  if (it == mesh.region_names.end()) return -1;
  const int r = static_cast<int>(it - mesh.region_names.begin());
  return static_cast<int>(std::count(mesh.triangle_region.begin(), mesh.triangle_region.end(), r));
}

std::string region_list(const TriangleMesh& mesh) {
  std::string s;
  for (const std::string& n : mesh.region_names) s += "'" + n + "' ";
  return s;
}

/// Binary STL bytes from float triangles (normals zero).
std::string binary_stl(const std::string& header, const std::vector<std::array<Corner, 3>>& tris) {
  std::string bytes(80, ' ');
  std::copy(header.begin(), header.begin() + static_cast<std::ptrdiff_t>(std::min<std::size_t>(header.size(), 80)), bytes.begin());
  const auto count = static_cast<std::uint32_t>(tris.size());
  bytes.append(reinterpret_cast<const char*>(&count), 4);
  for (const auto& t : tris) {
    const std::array<float, 3> normal{0.0F, 0.0F, 0.0F};
    bytes.append(reinterpret_cast<const char*>(normal.data()), 12);
    for (const Corner& c : t) bytes.append(reinterpret_cast<const char*>(c.data()), 12);
    bytes.append(2, '\0');
  }
  return bytes;
}

/// One ASCII STL solid from literal vertex text, three vertices per facet.
std::string ascii_solid(const std::string& name, const std::vector<std::array<std::string, 3>>& facets) {
  std::string s = "solid " + name + "\n";
  for (const auto& f : facets) {
    s += "  facet normal 0 0 1\n    outer loop\n";
    for (const std::string& v : f) s += "      vertex " + v + "\n";
    s += "    endloop\n  endfacet\n";
  }
  return s + "endsolid " + name + "\n";
}

/// Runs load_mesh and checks it throws exactly ErrorType with every keyword in its message.
template <class ErrorType>
void expect_error(const fs::path& path, const std::vector<std::string>& keywords, const MeshLoadOptions& options = {}) {
  SCOPED_TRACE(path.string());
  try {
    (void)load_mesh(path, options);
    ADD_FAILURE() << "load_mesh accepted " << path;
  } catch (const ErrorType& e) {
    const std::string what = e.what();
    for (const std::string& k : keywords) EXPECT_NE(what.find(k), std::string::npos) << "'" << k << "' missing from: " << what;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type for " << path << ": " << e.what();
  }
}

/// InputError whose message names the file, the problem and the fix.
void expect_input_error(const fs::path& path, const std::string& problem, const std::string& fix) {
  expect_error<InputError>(path, {path.string(), problem, fix});
}

// ---- The bundled meshes against the published table ---------------------------------------------

/// A row of data/meshes/README.md; box values are the published decimals (4 significant digits).
struct Published {
  const char* file;
  std::size_t triangles;
  std::array<const char*, 3> min;
  std::array<const char*, 3> max;
};

const std::vector<Published>& published_meshes() {
  static const std::vector<Published> rows{
      {"spot.obj", 5856, {"-0.4716", "-0.7368", "-0.6689"}, {"0.4716", "0.9536", "1.049"}},
      {"bob_small.ply", 500, {"-0.9162", "-0.5129", "-0.7347"}, {"0.9402", "0.4601", "0.7318"}},
      {"torus.obj", 4608, {"-1.25", "-0.25", "-1.25"}, {"1.25", "0.25", "1.25"}},
      {"plate_holes.STL", 1252, {"0", "0", "0"}, {"203.2", "304.8", "12.7"}},
      {"Spider_binary.stl", 1368, {"-3.115", "-4", "-1.649"}, {"3.115", "4", "1.649"}},
      {"sphereWithHole.stl", 285, {"0", "0", "0"}, {"3", "3", "3"}},
      {"demosthenes-low-res.obj", 16719, {"-0.7473", "-0.4922", "-0.5806"}, {"1.003", "2.201", "0.9548"}},
      {"moebius.obj", 448, {"-19.79", "-7.236", "-18.82"}, {"19.79", "7.236", "17.87"}},
  };
  return rows;
}

/// Half a unit in the last published digit: "-0.4716" -> 5e-5, "203.2" -> 0.05, "4" -> 0.5
/// (integers in the table are exact, so they get a float-rounding tolerance instead).
double published_tolerance(const std::string& decimal) {
  const std::size_t dot = decimal.find('.');
  if (dot == std::string::npos) return 1e-6 * std::max(1.0, std::abs(std::stod(decimal)));
  return 0.5 * std::pow(10.0, -static_cast<double>(decimal.size() - dot - 1));
}

TEST(MeshIo, EveryBundledMeshHasThePublishedTriangleCountAndBoundingBox) {
  for (const Published& row : published_meshes()) {
    SCOPED_TRACE(row.file);
    const TriangleMesh mesh = load_mesh(bundled(row.file));
    EXPECT_EQ(mesh.triangles.size(), row.triangles);
    EXPECT_EQ(mesh.triangle_region.size(), mesh.triangles.size());
    EXPECT_FALSE(mesh.region_names.empty());
    const BoundingBox box = bounding_box(mesh);
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_NEAR(box.min[k], std::stod(row.min[k]), published_tolerance(row.min[k])) << "min, axis " << k;
      EXPECT_NEAR(box.max[k], std::stod(row.max[k]), published_tolerance(row.max[k])) << "max, axis " << k;
    }
    for (const auto& t : mesh.triangles)
      for (int v : t) ASSERT_TRUE(v >= 0 && static_cast<std::size_t>(v) < mesh.vertices.size());
  }
}

TEST(MeshIo, BoundingBoxIsExactlyTheFloatCoordinatesOfTheFile) {
  expect_same_box(bounding_box(load_mesh(bundled("spot.obj"))), box_of(read_obj_vertices(bundled("spot.obj"))));
  expect_same_box(bounding_box(load_mesh(bundled("torus.obj"))), box_of(read_obj_vertices(bundled("torus.obj"))));
  expect_same_box(bounding_box(load_mesh(bundled("bob_small.ply"))),
                  box_of(read_binary_ply_vertices(read_bytes(bundled("bob_small.ply")))));
  for (const char* stl : {"plate_holes.STL", "Spider_binary.stl"}) {
    SCOPED_TRACE(stl);
    std::vector<Corner> corners;
    for (const auto& t : read_binary_stl(read_bytes(bundled(stl))))
      for (const Corner& c : t) corners.push_back(c);
    expect_same_box(bounding_box(load_mesh(bundled(stl))), box_of(corners));
  }
}

TEST(MeshIo, SpotWeldsToTheDistinctVertexLinesOfItsObj) {
  const std::vector<Corner> v = read_obj_vertices(bundled("spot.obj"));
  ASSERT_EQ(v.size(), 2930U);
  EXPECT_EQ(distinct_positions(v), 2930U);
  EXPECT_EQ(load_mesh(bundled("spot.obj")).vertices.size(), 2930U);
}

TEST(MeshIo, WeldedVertexCountsMatchEulerCharacteristicOfPublishedTopology) {
  // V = chi - F + E with E = (3F + boundary edges) / 2, chi = 2 - 2g (closed) or 1 (one hole,
  // genus 0), from the published triangle, boundary-edge and genus columns.
  struct Row {
    const char* file;
    long chi;
    long boundary_edges;
  };
  for (const Row& row : {Row{"spot.obj", 2, 0}, Row{"bob_small.ply", 0, 0}, Row{"torus.obj", 0, 0}, Row{"plate_holes.STL", -8, 0},
                         Row{"demosthenes-low-res.obj", 1, 67}}) {
    SCOPED_TRACE(row.file);
    const TriangleMesh mesh = load_mesh(bundled(row.file));
    const auto faces = static_cast<long>(mesh.triangles.size());
    const long edges = (3 * faces + row.boundary_edges) / 2;
    EXPECT_EQ(static_cast<long>(mesh.vertices.size()), row.chi - faces + edges);
  }
}

TEST(MeshIo, AsciiStlWeldsToItsDistinctVertexPositions) {
  // sphereWithHole's 9 boundary edges form three 3-edge loops pinched at two vertices (chi = -1),
  // so count positions directly from the text instead of from Euler's formula.
  std::ifstream in(bundled("sphereWithHole.stl"));
  std::vector<Corner> corners;
  std::string word;
  while (in >> word) {
    if (word != "vertex") continue;
    double x = 0, y = 0, z = 0;
    in >> x >> y >> z;
    corners.push_back({static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)});
  }
  ASSERT_EQ(corners.size(), 3U * 285U);
  EXPECT_EQ(distinct_positions(corners), 146U);
  EXPECT_EQ(load_mesh(bundled("sphereWithHole.stl")).vertices.size(), 146U);
}

TEST(MeshIo, StlWeldingIsExactAndCanBeTurnedOff) {
  const TriangleMesh raw = load_mesh(bundled("Spider_binary.stl"), {.weld = false});
  const TriangleMesh welded = load_mesh(bundled("Spider_binary.stl"));
  EXPECT_EQ(raw.vertices.size(), 3 * raw.triangles.size());  // STL stores a vertex per corner
  std::vector<Corner> corners;
  for (const auto& t : read_binary_stl(read_bytes(bundled("Spider_binary.stl"))))
    for (const Corner& c : t) corners.push_back(c);
  EXPECT_EQ(welded.vertices.size(), distinct_positions(corners));
  ASSERT_EQ(welded.triangles.size(), raw.triangles.size());
  for (std::size_t t = 0; t < raw.triangles.size(); ++t)
    for (std::size_t c = 0; c < 3; ++c)
      EXPECT_EQ(welded.vertices[static_cast<std::size_t>(welded.triangles[t][c])],
                raw.vertices[static_cast<std::size_t>(raw.triangles[t][c])]);
}

TEST(MeshIo, AsciiSpiderWrittenFromTheBinaryHasSameTopologyAndCoordinates) {
  // Written like assimp's Spider_ascii.stl: "%f" (6 decimals), same facet order.
  const std::vector<std::array<Corner, 3>> tris = read_binary_stl(read_bytes(bundled("Spider_binary.stl")));
  ASSERT_EQ(tris.size(), 1368U);
  std::string ascii = "solid NoName_1\n";
  char line[160];
  for (const auto& t : tris) {
    ascii += "  facet normal 0.000000 0.000000 0.000000\n    outer loop\n";
    for (const Corner& c : t) {
      std::snprintf(line, sizeof line, "      vertex %f %f %f\n", static_cast<double>(c[0]), static_cast<double>(c[1]),
                    static_cast<double>(c[2]));
      ascii += line;
    }
    ascii += "    endloop\n  endfacet\n";
  }
  ascii += "endsolid NoName_1\n";
  TempDir dir;
  const TriangleMesh from_ascii = load_mesh(dir.write("Spider_ascii.stl", ascii));
  const TriangleMesh from_binary = load_mesh(bundled("Spider_binary.stl"));

  ASSERT_EQ(from_ascii.triangles.size(), from_binary.triangles.size());
  ASSERT_EQ(from_ascii.vertices.size(), from_binary.vertices.size());
  EXPECT_EQ(from_ascii.triangles, from_binary.triangles);  // same facet order, same welded topology
  double max_difference = 0.0;
  for (std::size_t v = 0; v < from_ascii.vertices.size(); ++v)
    for (std::size_t k = 0; k < 3; ++k)
      max_difference = std::max(max_difference, std::abs(from_ascii.vertices[v][k] - from_binary.vertices[v][k]));
  // The text is within 5e-7 of the binary floats (6 decimals); assimp parses it back into a float,
  // which adds at most half a float ulp at |x| < 4 (2^-23), as for assimp's own Spider pair.
  EXPECT_LE(max_difference, 5e-7 + std::ldexp(1.0, -23));
  EXPECT_GT(max_difference, 0.0) << "the ASCII copy should carry rounded coordinates, or this test checks nothing";
}

TEST(MeshIo, BinaryStlWhoseHeaderStartsWithSolidLoadsAsBinary) {
  const std::string bytes = read_bytes(bundled("plate_holes.STL"));
  ASSERT_EQ(bytes.rfind("solid", 0), 0U) << "the trap needs a header starting with 'solid'";
  const TriangleMesh mesh = load_mesh(bundled("plate_holes.STL"));
  EXPECT_EQ(mesh.triangles.size(), 1252U);
  const auto tris = read_binary_stl(bytes);
  ASSERT_EQ(tris.size(), 1252U);
  for (std::size_t t = 0; t < tris.size(); ++t)
    for (std::size_t c = 0; c < 3; ++c)
      for (std::size_t k = 0; k < 3; ++k)
        ASSERT_EQ(mesh.vertices[static_cast<std::size_t>(mesh.triangles[t][c])][k], static_cast<double>(tris[t][c][k]))
            << "triangle " << t << " corner " << c;
}

TEST(MeshIo, MultiSolidAsciiStlKeepsEachSolidAsANamedRegion) {
  const std::string top = ascii_solid("top", {{"0 0 1", "1 0 1", "0 1 1"}, {"1 0 1", "1 1 1", "0 1 1"}});
  const std::string bottom = ascii_solid("bottom", {{"0 0 0", "0 1 0", "1 0 0"}, {"1 0 0", "0 1 0", "1 1 0"}, {"0 0 0", "1 0 0", "0 0 1"}});
  TempDir dir;
  const TriangleMesh mesh = load_mesh(dir.write("two_solids.stl", top + bottom));
  EXPECT_EQ(mesh.triangles.size(), 5U);
  EXPECT_EQ(mesh.region_names.size(), 2U) << region_list(mesh);
  EXPECT_EQ(triangles_in_region(mesh, "top"), 2) << region_list(mesh);
  EXPECT_EQ(triangles_in_region(mesh, "bottom"), 3) << region_list(mesh);
  // The regions follow the file: every triangle of "top" lies in the plane z = 1.
  const auto it = std::find(mesh.region_names.begin(), mesh.region_names.end(), "top");
  ASSERT_NE(it, mesh.region_names.end());
  const int top_region = static_cast<int>(it - mesh.region_names.begin());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (mesh.triangle_region[t] != top_region) continue;
    for (int v : mesh.triangles[t]) EXPECT_EQ(mesh.vertices[static_cast<std::size_t>(v)][2], 1.0);
  }
}

TEST(MeshIo, ObjGroupsKeepNamedRegionsAndQuadsAreFanTriangulated) {
  const std::string obj =
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\n"
      "g a\nf 1 4 3 2\nf 1 2 5\n"  // a quad (2 triangles) and a triangle
      "g b\nf 2 6 5\n";
  TempDir dir;
  const TriangleMesh mesh = load_mesh(dir.write("groups.obj", obj));
  EXPECT_EQ(mesh.triangles.size(), 4U);
  EXPECT_EQ(triangles_in_region(mesh, "a"), 3) << region_list(mesh);
  EXPECT_EQ(triangles_in_region(mesh, "b"), 1) << region_list(mesh);
  EXPECT_EQ(mesh.vertices.size(), 6U);
  EXPECT_NEAR(surface_area(mesh), 1.0 + 0.5 + 0.5, 1e-12);
}

TEST(MeshIo, OffFileWrittenByTheTestLoads) {
  // Unit tetrahedron, outward-oriented, with a comment line.
  const std::string off = "OFF\n# tetrahedron\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
  TempDir dir;
  const TriangleMesh mesh = load_mesh(dir.write("tetra.off", off));
  EXPECT_EQ(mesh.triangles.size(), 4U);
  EXPECT_EQ(mesh.vertices.size(), 4U);
  expect_same_box(bounding_box(mesh), BoundingBox{{0, 0, 0}, {1, 1, 1}});
  EXPECT_NEAR(signed_volume(mesh), 1.0 / 6.0, 1e-12);
}

TEST(MeshIo, AsciiPlyWrittenByTheTestLoadsWithQuadsTriangulated) {
  // Cube [0,2]^3 as 6 outward quads.
  const std::string ply =
      "ply\nformat ascii 1.0\ncomment cube\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 6\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n2 0 0\n2 2 0\n0 2 0\n0 0 2\n2 0 2\n2 2 2\n0 2 2\n"
      "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n";
  TempDir dir;
  const TriangleMesh mesh = load_mesh(dir.write("cube.ply", ply));
  EXPECT_EQ(mesh.triangles.size(), 12U);
  EXPECT_EQ(mesh.vertices.size(), 8U);
  expect_same_box(bounding_box(mesh), BoundingBox{{0, 0, 0}, {2, 2, 2}});
  EXPECT_NEAR(surface_area(mesh), 24.0, 1e-12);
  EXPECT_NEAR(signed_volume(mesh), 8.0, 1e-12);
}

TEST(MeshIo, ScaleAndTranslateMapTheBoundingBoxExactly) {
  const BoundingBox file_box = bounding_box(load_mesh(bundled("spot.obj")));
  // x_world = scale * x_file + translate, evaluated the same way here, so bit-identical.
  for (const MeshLoadOptions& options :
       {MeshLoadOptions{.scale = 0.5, .translate = {1.0, -2.0, 3.0}}, MeshLoadOptions{.scale = 0.001, .translate = {0.0, 0.0, 0.0}},
        MeshLoadOptions{.scale = 25.4, .translate = {-10.0, 0.125, 1e3}}}) {
    SCOPED_TRACE(options.scale);
    const TriangleMesh mesh = load_mesh(bundled("spot.obj"), options);
    const BoundingBox box = bounding_box(mesh);
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_EQ(box.min[k], options.scale * file_box.min[k] + options.translate[k]);
      EXPECT_EQ(box.max[k], options.scale * file_box.max[k] + options.translate[k]);
    }
    EXPECT_EQ(mesh.vertices.size(), 2930U);
    EXPECT_NEAR(surface_area(mesh), options.scale * options.scale * surface_area(load_mesh(bundled("spot.obj"))),
                1e-12 * options.scale * options.scale * 10.0);
  }
}

TEST(MeshIo, Utf8ByteOrderMarkInAsciiStlIsIgnored) {
  TempDir dir;
  const std::string original = read_bytes(bundled("sphereWithHole.stl"));
  const TriangleMesh with_bom = load_mesh(dir.write("bom.stl", "\xEF\xBB\xBF" + original));
  const TriangleMesh without = load_mesh(bundled("sphereWithHole.stl"));
  EXPECT_EQ(with_bom.triangles.size(), 285U);
  EXPECT_EQ(with_bom.triangles, without.triangles);
  EXPECT_EQ(with_bom.vertices, without.vertices);
  // A short one too, below the 84-byte binary header size.
  const TriangleMesh tiny = load_mesh(dir.write("bom_tiny.stl", "\xEF\xBB\xBF" + ascii_solid("t", {{"0 0 0", "1 0 0", "0 1 0"}})));
  EXPECT_EQ(tiny.triangles.size(), 1U);
}

// Some CAD exporters write the keywords in upper case; other readers accept any case.
TEST(MeshIo, AsciiStlKeywordsAreReadInAnyCase) {
  TempDir dir;
  const std::string original = read_bytes(bundled("sphereWithHole.stl"));
  const TriangleMesh lower = load_mesh(bundled("sphereWithHole.stl"));
  auto recased = [&](bool upper_only) {
    std::string text = original;
    const std::vector<std::pair<std::string, std::string>> words =
        upper_only ? std::vector<std::pair<std::string, std::string>>{{"endsolid", "ENDSOLID"},
                                                                      {"solid", "SOLID"},
                                                                      {"facet normal", "FACET NORMAL"},
                                                                      {"outer loop", "OUTER LOOP"},
                                                                      {"vertex", "VERTEX"},
                                                                      {"endloop", "ENDLOOP"},
                                                                      {"endfacet", "ENDFACET"}}
                   : std::vector<std::pair<std::string, std::string>>{
                         {"endsolid", "EndSolid"}, {"solid", "Solid"},     {"facet normal", "Facet Normal"}, {"outer loop", "outer Loop"},
                         {"vertex", "Vertex"},     {"endloop", "EndLoop"}, {"endfacet", "endFacet"}};
    for (const auto& [from, to] : words)
      for (std::size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size())) {
        // "endsolid" and "endfacet" hold "solid" and "facet": replace whole words only.
        if (at > 0 && std::isalpha(static_cast<unsigned char>(text[at - 1]))) continue;
        text.replace(at, from.size(), to);
      }
    return text;
  };
  for (const bool upper_only : {true, false}) {
    const std::string text = recased(upper_only);
    ASSERT_EQ(text.find("vertex"), std::string::npos) << "the test did not recase the file";
    const TriangleMesh mesh = load_mesh(dir.write(upper_only ? "upper.stl" : "mixed.stl", text));
    EXPECT_EQ(mesh.triangles, lower.triangles) << (upper_only ? "upper" : "mixed");
    EXPECT_EQ(mesh.vertices, lower.vertices) << (upper_only ? "upper" : "mixed");
    EXPECT_EQ(mesh.region_names, lower.region_names) << "the solid's name keeps its case";
  }
}

// ---- Bad input: each throws the right type, naming the file, the problem and the fix --------------

TEST(MeshIo, MissingFileThrowsInputError) {
  TempDir dir;
  expect_input_error(dir.path() / "no_such_mesh.stl", "does not exist", "check the path");
}

TEST(MeshIo, DirectoryThrowsInputError) {
  TempDir dir;
  fs::create_directory(dir.path() / "looks_like.obj");
  expect_input_error(dir.path() / "looks_like.obj", "is a directory", "give the path");
}

// A device or a FIFO would block the read forever, or never end it: refused before it opens.
TEST(MeshIo, NonRegularFilesThrowInputErrorBeforeTheyAreRead) {
  TempDir dir;
  const fs::path fifo = dir.path() / "pipe.stl";
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  expect_input_error(fifo, "is a FIFO (named pipe), not a regular file", "give the path");
  const fs::path zero = dir.path() / "zero.obj";
  fs::create_symlink("/dev/zero", zero);
  expect_input_error(zero, "is a character device, not a regular file", "give the path");
}

TEST(MeshIo, EmptyFileThrowsInputError) {
  TempDir dir;
  for (const char* name : {"empty.stl", "empty.obj", "empty.ply", "empty.off"})
    expect_input_error(dir.write(name, ""), "empty", "re-export");
}

TEST(MeshIo, TruncatedBinaryStlThrowsInputError) {
  TempDir dir;
  const std::string spider = read_bytes(bundled("Spider_binary.stl"));
  for (std::size_t keep : {std::size_t{84 + 50 * 10 + 17}, spider.size() - 1, std::size_t{100}})
    expect_input_error(dir.write("spider_cut_" + std::to_string(keep) + ".stl", spider.substr(0, keep)), "truncated", "re-export");
  // The assimp trap: a truncated binary whose header starts with "solid" must not be read as ASCII.
  const std::string plate = read_bytes(bundled("plate_holes.STL"));
  expect_input_error(dir.write("plate_cut.stl", plate.substr(0, plate.size() / 2)), "truncated", "re-export");
  // Cut inside the 84-byte header.
  expect_error<InputError>(dir.write("header_only.stl", spider.substr(0, 60)), {"header_only.stl", "not a mesh"});
}

TEST(MeshIo, BinaryStlHeaderClaimingMoreTrianglesThanTheFileHoldsThrowsInputError) {
  TempDir dir;
  for (const char* source : {"Spider_binary.stl", "plate_holes.STL"}) {
    std::string bytes = read_bytes(bundled(source));
    std::uint32_t count = 0;
    std::memcpy(&count, bytes.data() + 80, 4);
    const std::uint32_t claimed = count + 1000;
    std::memcpy(bytes.data() + 80, &claimed, 4);
    const fs::path p = dir.write(std::string("claims_more_") + source, bytes);
    expect_error<InputError>(p, {p.string(), "declares " + std::to_string(claimed) + " triangles", "re-export"});
  }
}

TEST(MeshIo, NanCoordinatesThrowInputError) {
  TempDir dir;
  for (const char* nan : {"nan", "NaN", "-nan"}) {
    const std::string n = nan;
    expect_input_error(dir.write("nan_" + n + ".stl", ascii_solid("s", {{"0 0 0", "1 0 0", "0 " + n + " 0"}})), "non-finite",
                       "fix or remove");
    expect_input_error(dir.write("nan_" + n + ".obj", "v 0 0 0\nv 1 0 0\nv 0 1 " + n + "\nf 1 2 3\n"), "non-finite", "fix or remove");
  }
  const float q = std::numeric_limits<float>::quiet_NaN();
  expect_input_error(dir.write("nan_binary.stl", binary_stl("binary with nan", {{{{0, 0, 0}, {1, 0, 0}, {0, q, 0}}}})), "non-finite",
                     "fix or remove");
}

TEST(MeshIo, InfiniteCoordinatesThrowInputError) {
  TempDir dir;
  expect_input_error(dir.write("inf.stl", ascii_solid("s", {{"0 0 0", "inf 0 0", "0 1 0"}})), "non-finite", "fix or remove");
  expect_input_error(dir.write("inf.obj", "v 0 0 0\nv 1 0 0\nv 0 -inf 0\nf 1 2 3\n"), "non-finite", "fix or remove");
  expect_input_error(dir.write("infinity.obj", "v 0 0 0\nv 1 0 0\nv 0 Infinity 0\nf 1 2 3\n"), "non-finite", "fix or remove");
  // Overflows float (assimp would read infinity): said as what it is, with its line.
  expect_input_error(dir.write("overflow.obj", "v 0 0 0\nv 1 0 0\nv 0 1e999 0\nf 1 2 3\n"), "line 3", "beyond single precision");
  expect_input_error(dir.write("overflow308.obj", "v 0 0 0\nv 1e308 0 0\nv 0 1 0\nf 1 2 3\n"), "line 2", "beyond single precision");
  const float inf = std::numeric_limits<float>::infinity();
  expect_input_error(dir.write("inf_binary.stl", binary_stl("binary with inf", {{{{0, 0, 0}, {-inf, 0, 0}, {0, 1, 0}}}})), "non-finite",
                     "fix or remove");
}

TEST(MeshIo, OnlyZeroAreaFacesThrowInputError) {
  TempDir dir;
  expect_input_error(dir.write("collinear.stl", ascii_solid("s", {{"0 0 0", "1 0 0", "2 0 0"}, {"0 0 0", "0 0 0", "0 1 0"}})), "zero-area",
                     "check the export");
  expect_input_error(dir.write("collapsed.obj", "v 0 0 0\nv 1 1 1\nv 2 2 2\nf 1 2 3\nf 1 1 2\n"), "zero-area", "check the export");
  expect_input_error(dir.write("zero_binary.stl", binary_stl("zero area", {{{{1, 1, 1}, {1, 1, 1}, {1, 1, 1}}}})), "zero-area",
                     "check the export");
}

TEST(MeshIo, OneZeroAreaFaceAmongGoodOnesIsKept) {
  // Degenerate faces are a defect for the mesh check to report, not bad input (Spider has 56).
  TempDir dir;
  const TriangleMesh mesh = load_mesh(dir.write("mixed.stl", ascii_solid("s", {{"0 0 0", "1 0 0", "0 1 0"}, {"0 0 0", "1 0 0", "2 0 0"}})));
  EXPECT_EQ(mesh.triangles.size(), 2U);
}

TEST(MeshIo, NonMeshFilesThrowInputError) {
  TempDir dir;
  const std::string text =
      "Dear reader,\nthis is a shopping list, not a mesh.\n- eggs\n- flour\n- 3 apples\n"
      "It is long enough to pass the 84-byte binary STL header size check easily.\n";
  std::string png = "\x89PNG\r\n\x1a\n";
  png.append("\0\0\0\rIHDR", 8);
  for (int i = 0; i < 600; ++i) png.push_back(static_cast<char>((i * 73 + 11) % 256));

  const fs::path text_obj = dir.write("notes.obj", text);
  expect_error<InputError>(text_obj, {text_obj.string(), "no triangles", "export the surface"});
  const fs::path text_stl = dir.write("notes.stl", text);
  expect_error<InputError>(text_stl, {text_stl.string(), "is text but not ASCII STL", "solid"});
  const fs::path short_stl = dir.write("short.stl", "just words\n");
  expect_error<InputError>(short_stl, {short_stl.string(), "not a mesh"});
  const fs::path png_stl = dir.write("image.stl", png);
  expect_error<InputError>(png_stl, {png_stl.string(), "corrupt"});
  const fs::path png_obj = dir.write("image.obj", png);
  expect_error<InputError>(png_obj, {png_obj.string()});
  const fs::path png_png = dir.write("image.png", png);
  expect_error<InputError>(png_png, {png_png.string(), "supported formats are"});
  const fs::path text_ply = dir.write("notes.ply", text);
  expect_error<InputError>(text_ply, {text_ply.string()});
  const fs::path text_off = dir.write("notes.off", text);
  expect_error<InputError>(text_off, {text_off.string()});
}

TEST(MeshIo, FaceIndexOutOfRangeThrowsInputError) {
  // assimp's OFF reader clamps such an index to the last vertex silently; the loader must not.
  TempDir dir;
  expect_input_error(dir.write("bad_index.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 7\n"), "face index 7", "re-export");
  expect_input_error(dir.write("negative_index.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n"), "face index -1", "re-export");
  const std::string ply_header =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  expect_input_error(dir.write("bad_index.ply", ply_header + "3 0 1 5\n"), "face index 5", "re-export");
  const fs::path obj = dir.write("bad_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 99\n");
  expect_error<InputError>(obj, {obj.string(), "line 5", "refers to vertex 99", "defines 3 vertices"});
  const fs::path back = dir.write("bad_relative.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n");
  expect_error<InputError>(back, {back.string(), "line 4", "refers to vertex -4"});
}

/// Peak resident memory of this process so far, bytes.
long peak_rss_bytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss * 1024L;
}

/// A header that lies about its size is refused before anything is allocated for it: in well
/// under a second, the peak memory of the process unchanged (assimp 5.2 reserved the declared
/// counts: 4.8 GB for a 30-byte OFF), and the message names the declared and the possible counts.
void expect_refused_without_allocating(const fs::path& path, const std::vector<std::string>& keywords) {
  const long before = peak_rss_bytes();
  const auto start = std::chrono::steady_clock::now();
  expect_error<InputError>(path, keywords);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_LT(seconds, 0.5) << path;
  EXPECT_LT(peak_rss_bytes() - before, 64L << 20) << path << ": the loader allocated for the declared counts";
}

TEST(MeshIo, HeadersThatLieAboutTheirSizeAreRefusedBeforeAllocating) {
  TempDir dir;
  expect_refused_without_allocating(dir.write("lie.off", "OFF\n1000000000 1000000000 0\n"),
                                    {"declares 1000000000 vertices and 1000000000 faces", "at most 0 vertices"});
  // Enough room for the vertices, not for the faces.
  expect_refused_without_allocating(dir.write("lie_faces.off", "OFF\n3 100000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n"),
                                    {"declares 3 vertices and 100000000 faces", "at most", "faces after 3 vertices"});
  const std::string ply_props =
      "property float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  expect_refused_without_allocating(
      dir.write("lie_ascii.ply", "ply\nformat ascii 1.0\nelement vertex 1000000000\n" + ply_props + "0 0 0\n"),
      {"declares 1000000000 vertex elements", "at most 1 vertex element "});
  std::string binary = "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000\n" + ply_props;
  binary.append(36, '\0');  // three vertices of 12 bytes
  expect_refused_without_allocating(dir.write("lie_binary.ply", binary),
                                    {"declares 1000000000 vertex elements", "at most 3 vertex elements"});
  std::string stl = binary_stl("lying", {{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}}});
  const std::uint32_t claimed = 1000000000;
  std::memcpy(stl.data() + 80, &claimed, 4);
  expect_refused_without_allocating(dir.write("lie.stl", stl), {"declares 1000000000 triangles", "at most 1 triangle;"});
}

TEST(MeshIo, TruncatedTextAndBinaryPlyAndOffSayWhereTheyEnd) {
  TempDir dir;
  expect_input_error(dir.write("short.off", "OFF\n4 1 0\n0.0 0.0 0.0\n1.0 0.0 0.0\n0.0 1.0 0.0\n0.0 0.0 1.0\n"),
                     "declares 1 faces but holds only 0 face lines", "re-export");
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  std::string ply = header;
  ply.append(36, '\0');
  ply.push_back('\3');  // a triangle whose three indices are missing
  expect_input_error(dir.write("cut.ply", ply), "ends inside face 0", "truncated");
}

TEST(MeshIo, NonNumericCoordinatesAreNamedWithTheirLine) {
  // assimp read 'v a b c' as nothing and then said "vertex index out of range".
  TempDir dir;
  expect_input_error(dir.write("letters.obj", "v 0 0 0\nv a b c\nv 1 0 0\nv 0 1 0\nf 1 3 4\n"),
                     "line 2: vertex coordinate 'a' is not a number", "fix that line");
  expect_input_error(dir.write("comma.off", "OFF\n3 1 0\n0 0 0\n1,5 0 0\n0 1 0\n3 0 1 2\n"), "line 4: vertex coordinate '1,5'",
                     "fix that line");
  expect_input_error(dir.write("letters.stl", ascii_solid("s", {{"0 0 0", "1 zero 0", "0 1 0"}})), "line 5: vertex coordinate 'zero'",
                     "fix that line");
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 x 0\n3 0 1 2\n";
  expect_input_error(dir.write("letters.ply", ply), "line 12: vertex coordinate 'x'", "fix that line");
  // A group name that merely starts with "nan" or "inf" is no coordinate.
  const TriangleMesh ok = load_mesh(dir.write("names.obj", "g nan_part\nv 0 0 0\nv 1 0 0\nv 0 1 0\ng inflow\nf 1 2 3\n"));
  EXPECT_EQ(ok.triangles.size(), 1U);
}

TEST(MeshIo, Utf16TextIsRefusedAsUtf16) {
  // It used to load as "no triangles".
  TempDir dir;
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  std::string le = "\xFF\xFE", be = "\xFE\xFF", bare;
  for (char c : obj) {
    le += c, le += '\0';
    be += '\0', be += c;
    bare += c, bare += '\0';
  }
  for (const auto& [name, bytes] : {std::pair{"le.obj", le}, {"be.obj", be}, {"bare.obj", bare}, {"le.stl", "\xFF\xFE" + bare}})
    expect_input_error(dir.write(name, bytes), "UTF-16", "save it as UTF-8");
  expect_input_error(dir.write("garbage.obj", std::string("v 0 0 0\n\x01\x02\x03 binary", 18)), "not a text file", "wrong extension");
}

TEST(MeshIo, AsciiStlCutMidFacetThrowsInputError) {
  TempDir dir;
  const std::string sphere = read_bytes(bundled("sphereWithHole.stl"));
  const fs::path cut = dir.write("sphere_cut.stl", sphere.substr(0, sphere.size() / 2));
  expect_error<InputError>(cut, {cut.string(), "cannot read", "supported formats"});
}

TEST(MeshIo, NonPositiveOrNonFiniteScaleThrowsParameterError) {
  for (double scale : {0.0, -1.0, -0.001, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    SCOPED_TRACE(scale);
    expect_error<ParameterError>(bundled("spot.obj"), {"scale", "positive"}, {.scale = scale});
  }
  expect_error<ParameterError>(bundled("spot.obj"), {"translation"}, {.translate = {0.0, std::numeric_limits<double>::infinity(), 0.0}});
  // Parameters are checked before the file: a bad scale on a missing file is still a ParameterError.
  expect_error<ParameterError>(bundled("no_such_file.obj"), {"scale"}, {.scale = 0.0});
}

}  // namespace
}  // namespace nlgeo

namespace nlgeo {
namespace {

TEST(MeshIo, SavedMeshesReloadWithTheSameTrianglesAndRegions) {
  TempDir dir;
  TriangleMesh mesh = load_mesh(bundled("bob_small.ply"));
  mesh.region_names = {"left", "right"};
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    mesh.triangle_region[t] = mesh.vertices[static_cast<std::size_t>(mesh.triangles[t][0])][0] < 0.0 ? 0 : 1;
  for (const char* name : {"bob.obj", "bob.stl", "bob.ply"}) {
    const fs::path file = dir.path() / name;
    save_mesh(file, mesh);
    const TriangleMesh back = load_mesh(file);
    ASSERT_EQ(back.triangles.size(), mesh.triangles.size()) << name;
    EXPECT_EQ(back.vertices.size(), mesh.vertices.size()) << name;                           // welded again to the same vertices
    EXPECT_NEAR(surface_area(back), surface_area(mesh), 1e-6 * surface_area(mesh)) << name;  // float storage
    EXPECT_NEAR(signed_volume(back), signed_volume(mesh), 1e-6 * std::abs(signed_volume(mesh))) << name;
    if (std::string(name) == "bob.obj") {
      EXPECT_EQ(back.region_names, mesh.region_names);  // OBJ groups keep the regions
    }
  }
  EXPECT_TRUE(std::none_of(fs::directory_iterator(dir.path()), fs::directory_iterator(), [](const fs::directory_entry& e) {
    return e.path().filename().string().rfind(".", 0) == 0;
  })) << "a temporary file was left behind";
}

TEST(MeshIo, SaveRefusesUnknownFormatsAndMissingDirectories) {
  TempDir dir;
  const TriangleMesh mesh = load_mesh(bundled("bob_small.ply"));
  EXPECT_THROW(save_mesh(dir.path() / "bob.off", mesh), ParameterError);
  EXPECT_THROW(save_mesh(dir.path() / "missing" / "bob.obj", mesh), OutputError);
}

}  // namespace
}  // namespace nlgeo
