// VTK writers and AtomicFile.
//
// Oracle: every file is read back by VTK itself (tests/read_vtk.py under /usr/bin/python3 with
// Debian's python3-vtk9), so a pass means ParaView reads what we meant to write. Float64 values
// must come back bit-exact, Float32 values equal to the written double rounded to float.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlgeo/geometry/atomic_file.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/uniform_grid.hpp>
#include <nlgeo/geometry/vtk_writer.hpp>

#include "tests/test_support.hpp"

#ifndef NLGEO_SOURCE_DIR
#define NLGEO_SOURCE_DIR "."
#endif

namespace nlgeo {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using nlgeo_test::json_number;
using nlgeo_test::json_numbers;
using nlgeo_test::read_bytes;
using nlgeo_test::shell_quote;

// ---- running the VTK reader --------------------------------------------------------------------

struct ReaderRun {
  int status = -1;
  std::string out;
  std::string err;
};

/// Runs tests/read_vtk.py on `file` and returns its exit status, stdout and stderr.
ReaderRun run_reader(const fs::path& file, const std::string& array, const std::string& indices = "") {
  const fs::path script = fs::path(NLGEO_SOURCE_DIR) / "tests" / "read_vtk.py";
  if (!fs::exists(script)) throw std::runtime_error("read_vtk.py not found at " + script.string());
  const fs::path err_file = file.parent_path() / ("reader_stderr_" + std::to_string(::getpid()) + ".txt");
  std::string command = "/usr/bin/python3 " + shell_quote(script.string()) + " " + shell_quote(file.string()) + " " + shell_quote(array);
  if (!indices.empty()) command += " " + shell_quote(indices);
  command += " 2>" + shell_quote(err_file.string());
  ReaderRun run;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) throw std::runtime_error("popen failed for: " + command);
  char buffer[65536];
  std::size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0) run.out.append(buffer, n);
  const int status = ::pclose(pipe);
  run.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  run.err = read_bytes(err_file);
  fs::remove(err_file);
  return run;
}

/// Reads `array` from `file` through VTK; throws (failing the test) if the reader fails.
json read_back(const fs::path& file, const std::string& array, const std::string& indices = "") {
  const ReaderRun run = run_reader(file, array, indices);
  if (run.status != 0) {
    throw std::runtime_error("read_vtk.py failed with status " + std::to_string(run.status) + " on " + file.string() + ": " + run.err +
                             " (is python3-vtk9 installed for /usr/bin/python3?)");
  }
  return json::parse(run.out);
}

double to_float(double v) { return static_cast<double>(static_cast<float>(v)); }

/// Checks a read-back array against what was written, value by value.
void expect_array_matches(const json& dataset, const DenseArray& written) {
  SCOPED_TRACE("array " + written.name);
  const json& array = dataset.at("array");
  EXPECT_EQ(array.at("name").get<std::string>(), written.name);
  EXPECT_EQ(static_cast<int>(json_number(array.at("components"))), written.components);
  EXPECT_EQ(static_cast<std::size_t>(json_number(array.at("tuples"))),
            written.values.size() / static_cast<std::size_t>(written.components));
  EXPECT_TRUE(dataset.at("warnings").empty());
  const char* expected_type = written.kind == DenseArray::Kind::Float64   ? "double"
                              : written.kind == DenseArray::Kind::Float32 ? "float"
                                                                          : "int";
  EXPECT_EQ(array.at("data_type").get<std::string>(), expected_type);
  const std::vector<double> values = json_numbers(array.at("values"));
  ASSERT_EQ(values.size(), written.values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double expected = written.kind == DenseArray::Kind::Float32 ? to_float(written.values[i]) : written.values[i];
    if (std::isnan(expected)) {
      EXPECT_TRUE(std::isnan(values[i])) << "index " << i;
    } else {
      EXPECT_EQ(values[i], expected) << "index " << i;  // exact: Float64 and rounded Float32
    }
  }
}

void expect_grid_matches(const json& dataset, const UniformGrid& grid) {
  EXPECT_EQ(dataset.at("type").get<std::string>(), "ImageData");
  const std::vector<double> dims = json_numbers(dataset.at("dims"));
  const std::vector<double> origin = json_numbers(dataset.at("origin"));
  const std::vector<double> spacing = json_numbers(dataset.at("spacing"));
  ASSERT_EQ(dims.size(), 3u);
  ASSERT_EQ(origin.size(), 3u);
  ASSERT_EQ(spacing.size(), 3u);
  for (std::size_t a = 0; a < 3; ++a) {
    EXPECT_EQ(dims[a], grid.dims[a]) << "axis " << a;
    EXPECT_EQ(origin[a], grid.origin[a]) << "axis " << a;  // exact: shortest round-trip decimal
    EXPECT_EQ(spacing[a], grid.spacing) << "axis " << a;
  }
  EXPECT_EQ(json_number(dataset.at("number_of_points")), static_cast<double>(grid.node_count()));
}

/// A fresh empty directory per test, removed afterwards.
class TempDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("nlgeo_vtk_" + std::to_string(::getpid()) + "_" + info->test_suite_name() + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename().string());
    return names;
  }
  fs::path dir_;
};

/// Node values of f(x) over the grid, x fastest.
template <class F>
std::vector<double> sample(const UniformGrid& grid, int components, F f) {
  std::vector<double> values;
  for (std::int64_t n = 0; n < grid.node_count(); ++n) {
    const Vec3 x = grid.position(grid.coord(n));
    for (int c = 0; c < components; ++c) values.push_back(f(x, c));
  }
  return values;
}

using VtkWriter = TempDirTest;
using AtomicFileTest = TempDirTest;
using ReadVtkScript = TempDirTest;

// ---- ImageData ---------------------------------------------------------------------------------

TEST_F(VtkWriter, ImageDataRoundTripsThroughVtkReader) {
  // Non-cubic dims, non-zero origin, a spacing with no exact decimal form.
  const UniformGrid grid{.dimension = 3, .origin = {-1.5, 0.25, 2.0}, .spacing = 0.1, .dims = {4, 3, 5}};
  const auto linear = [](const Vec3& x, int) { return x[0] + 2.0 * x[1] + 3.0 * x[2]; };
  const std::vector<DenseArray> arrays{
      {.name = "f", .components = 1, .values = sample(grid, 1, linear)},
      {.name = "velocity",
       .components = 3,
       .values = sample(grid, 3, [](const Vec3& x, int c) { return c == 0   ? x[0] * x[1]
                                                                   : c == 1 ? std::sin(x[2])
                                                                            : -x[2]; })},
      {.name = "f_single", .components = 1, .values = sample(grid, 1, linear), .kind = DenseArray::Kind::Float32},
      {.name = "region",
       .components = 1,
       .values = sample(grid, 1, [&](const Vec3& x, int) { return std::round((x[0] - x[2]) / grid.spacing) - 7.0; }),
       .kind = DenseArray::Kind::Int32},
  };
  const fs::path file = dir_ / "grid3d.vti";
  write_vti(file, grid, arrays);

  for (const DenseArray& array : arrays) {
    const json dataset = read_back(file, array.name);
    expect_grid_matches(dataset, grid);
    expect_array_matches(dataset, array);
  }
  const std::string text = read_bytes(file);
  EXPECT_NE(text.find("<AppendedData encoding=\"raw\">"), std::string::npos);
  EXPECT_NE(text.find("header_type=\"UInt64\""), std::string::npos);
  EXPECT_NE(text.find("byte_order=\"LittleEndian\""), std::string::npos);
  EXPECT_NE(text.find("WholeExtent=\"0 3 0 2 0 4\""), std::string::npos);
}

TEST_F(VtkWriter, OneDimensionalGridHasSingleNodeOnUnusedAxes) {
  const UniformGrid grid{.dimension = 1, .origin = {3.5, 0.0, 0.0}, .spacing = 0.5, .dims = {7, 1, 1}};
  const DenseArray f{.name = "x_squared", .values = sample(grid, 1, [](const Vec3& x, int) { return x[0] * x[0]; })};
  const fs::path file = dir_ / "line.vti";
  write_vti(file, grid, {f});
  const json dataset = read_back(file, f.name);
  expect_grid_matches(dataset, grid);
  expect_array_matches(dataset, f);
}

TEST_F(VtkWriter, TwoDimensionalGridRoundTripsFloat32AndInt32) {
  const UniformGrid grid{.dimension = 2, .origin = {-0.3, 1.7, 0.0}, .spacing = 1.0 / 3.0, .dims = {5, 8, 1}};
  const std::vector<DenseArray> arrays{
      {.name = "f", .values = sample(grid, 1, [](const Vec3& x, int) { return x[0] + 2.0 * x[1]; }), .kind = DenseArray::Kind::Float32},
      {.name = "gradient",
       .components = 2,
       .values = sample(grid, 2, [](const Vec3&, int c) { return c + 1.0; }),
       .kind = DenseArray::Kind::Float32},
      {.name = "node_id",
       .values = sample(grid, 1,
                        [&](const Vec3& x, int) {
                          return std::round((x[0] - grid.origin[0]) / grid.spacing) +
                                 5.0 * std::round((x[1] - grid.origin[1]) / grid.spacing);
                        }),
       .kind = DenseArray::Kind::Int32},
  };
  const fs::path file = dir_ / "plane.vti";
  write_vti(file, grid, arrays);
  for (const DenseArray& array : arrays) {
    const json dataset = read_back(file, array.name);
    expect_grid_matches(dataset, grid);
    expect_array_matches(dataset, array);
  }
  // node_id is the linear index, so VTK's point order is x fastest as documented.
  const std::vector<double> ids = json_numbers(read_back(file, "node_id").at("array").at("values"));
  for (std::size_t n = 0; n < ids.size(); ++n) EXPECT_EQ(ids[n], static_cast<double>(n));
}

TEST_F(VtkWriter, LargeImageDataSummaryMatchesWrittenValues) {
  // 15000 nodes: beyond read_vtk.py's value listing, so count/min/max/sum and sampled indices.
  const UniformGrid grid{.dimension = 3, .origin = {0.5, -2.0, 1.0}, .spacing = 0.05, .dims = {30, 20, 25}};
  const DenseArray f{.name = "f", .values = sample(grid, 1, [](const Vec3& x, int) { return x[0] + 2.0 * x[1] + 3.0 * x[2]; })};
  const fs::path file = dir_ / "large.vti";
  write_vti(file, grid, {f});
  const std::vector<std::size_t> probes{0, 1, 29, 30, 599, 600, 7777, 14999};
  std::string indices;
  for (const std::size_t p : probes) indices += (indices.empty() ? "" : ",") + std::to_string(p);
  const json dataset = read_back(file, "f", indices);
  expect_grid_matches(dataset, grid);
  const json& array = dataset.at("array");
  EXPECT_EQ(json_number(array.at("count")), 15000.0);
  EXPECT_EQ(json_number(array.at("nan_count")), 0.0);
  double lo = f.values[0], hi = f.values[0], sum = 0.0;
  for (const double v : f.values) {
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    sum += v;
  }
  EXPECT_EQ(json_number(array.at("min")), lo);
  EXPECT_EQ(json_number(array.at("max")), hi);
  EXPECT_NEAR(json_number(array.at("sum")), sum, 1e-9 * std::abs(sum));
  const std::vector<double> first = json_numbers(array.at("first"));
  ASSERT_EQ(first.size(), 20u);
  for (std::size_t i = 0; i < first.size(); ++i) EXPECT_EQ(first[i], f.values[i]);
  ASSERT_EQ(array.at("at").size(), probes.size());
  for (std::size_t k = 0; k < probes.size(); ++k) {
    EXPECT_EQ(json_number(array.at("at")[k][0]), static_cast<double>(probes[k]));
    EXPECT_EQ(json_number(array.at("at")[k][1]), f.values[probes[k]]) << "index " << probes[k];
  }
}

TEST_F(VtkWriter, SparseFieldsAreExpandedWithTheirFillValues) {
  ActiveSet active;
  active.grid = UniformGrid{.dimension = 2, .origin = {1.0, 2.0, 0.0}, .spacing = 0.25, .dims = {4, 3, 1}};
  active.nodes = {1, 2, 5, 6, 11};
  std::vector<double> phi, grad;
  for (std::size_t a = 0; a < active.size(); ++a) {
    const Vec3 x = active.position(a);
    phi.push_back(x[0] - 2.0 * x[1]);
    grad.push_back(x[0]);
    grad.push_back(-x[1]);
  }
  const std::vector<GridField> fields{
      {.name = "phi", .components = 1, .values = phi},
      {.name = "grad", .components = 2, .values = grad, .single_precision = true},
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const fs::path file = dir_ / "sparse.vti";
  write_vti(file, active, fields, {nan, -1.0});

  DenseArray phi_dense{.name = "phi", .values = std::vector<double>(12, nan)};
  DenseArray grad_dense{.name = "grad", .components = 2, .values = std::vector<double>(24, -1.0), .kind = DenseArray::Kind::Float32};
  for (std::size_t a = 0; a < active.size(); ++a) {
    const auto n = static_cast<std::size_t>(active.nodes[a]);
    phi_dense.values[n] = phi[a];
    grad_dense.values[2 * n] = grad[2 * a];
    grad_dense.values[2 * n + 1] = grad[2 * a + 1];
  }
  const json phi_read = read_back(file, "phi");
  expect_grid_matches(phi_read, active.grid);
  expect_array_matches(phi_read, phi_dense);
  expect_array_matches(read_back(file, "grad"), grad_dense);
}

TEST_F(VtkWriter, ArrayNamesWithXmlSpecialCharactersRoundTrip) {
  const UniformGrid grid{.dimension = 1, .origin = {0.0, 0.0, 0.0}, .spacing = 1.0, .dims = {3, 1, 1}};
  const DenseArray f{.name = "a<b & \"c\" 'd'>", .values = {1.0, -2.0, 3.0}};
  const fs::path file = dir_ / "names.vti";
  write_vti(file, grid, {f});
  expect_array_matches(read_back(file, f.name), f);
}

// ---- parallel ImageData (.pvti + one .vti piece per rank) ----------------------------------------

/// The values of planes z_first..z_last of a whole-grid array (x fastest, so one contiguous range).
DenseArray slab_of(const DenseArray& whole, const UniformGrid& grid, int z_first, int z_last) {
  const auto per_plane =
      static_cast<std::size_t>(grid.dims[0]) * static_cast<std::size_t>(grid.dims[1]) * static_cast<std::size_t>(whole.components);
  DenseArray slab = whole;
  slab.values.assign(whole.values.begin() + static_cast<std::ptrdiff_t>(per_plane * static_cast<std::size_t>(z_first)),
                     whole.values.begin() + static_cast<std::ptrdiff_t>(per_plane * static_cast<std::size_t>(z_last + 1)));
  return slab;
}

/// Expects two read-back arrays to be the same: type, shape, every value (NaN where NaN) and "at".
void expect_same_array(const json& got, const json& want) {
  EXPECT_EQ(got.at("name").get<std::string>(), want.at("name").get<std::string>());
  EXPECT_EQ(got.at("data_type").get<std::string>(), want.at("data_type").get<std::string>());
  EXPECT_EQ(json_number(got.at("components")), json_number(want.at("components")));
  EXPECT_EQ(json_number(got.at("tuples")), json_number(want.at("tuples")));
  const auto same = [](double a, double b) { return std::isnan(a) ? std::isnan(b) : a == b; };
  const std::vector<double> got_values = json_numbers(got.at("values"));
  const std::vector<double> want_values = json_numbers(want.at("values"));
  ASSERT_EQ(got_values.size(), want_values.size());
  for (std::size_t i = 0; i < got_values.size(); ++i) EXPECT_TRUE(same(got_values[i], want_values[i])) << "index " << i;
  ASSERT_EQ(got.at("at").size(), want.at("at").size());
  for (std::size_t k = 0; k < got.at("at").size(); ++k) {
    EXPECT_EQ(json_number(got.at("at")[k][0]), json_number(want.at("at")[k][0]));
    EXPECT_TRUE(same(json_number(got.at("at")[k][1]), json_number(want.at("at")[k][1]))) << "index " << json_number(want.at("at")[k][0]);
  }
}

/// A 7 x 5 x 11 grid with f = x + 10 y + 100 z (NaN at some nodes, on every plane), a Float32
/// vector with NaN components and an Int32 node id: the arrays a run would split over ranks.
struct SlabCase {
  UniformGrid grid{.dimension = 3, .origin = {-1.5, 0.25, 2.0}, .spacing = 0.1, .dims = {7, 5, 11}};
  std::vector<DenseArray> arrays;
  SlabCase() {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const auto ijk = [this](const Vec3& x) {
      Coord c;
      for (std::size_t a = 0; a < 3; ++a) c[a] = static_cast<int>(std::lround((x[a] - grid.origin[a]) / grid.spacing));
      return c;
    };
    arrays = {
        {.name = "f",
         .values = sample(grid, 1,
                          [&](const Vec3& x, int) {
                            const Coord c = ijk(x);
                            return (c[0] + 2 * c[1] + c[2]) % 6 == 0 ? nan : x[0] + 10.0 * x[1] + 100.0 * x[2];
                          })},
        {.name = "v",
         .components = 3,
         .values = sample(grid, 3, [&](const Vec3& x, int c) { return c == 2 && ijk(x)[0] == 3 ? nan : x[static_cast<std::size_t>(c)]; }),
         .kind = DenseArray::Kind::Float32},
        {.name = "id",
         .values = sample(grid, 1, [&](const Vec3& x, int) { return static_cast<double>(grid.linear_index(ijk(x))); }),
         .kind = DenseArray::Kind::Int32},
    };
  }
  /// Flat value indices of nodes on and next to every plane the splits below share.
  std::string probes(int components) const {
    std::string indices;
    for (const int k : {0, 3, 4, 5, 6, 7, 10}) {
      for (const Coord& c : {Coord{0, 0, k}, Coord{3, 2, k}, Coord{6, 4, k}}) {
        for (int comp = 0; comp < components; ++comp) {
          indices += (indices.empty() ? "" : ",") + std::to_string(grid.linear_index(c) * components + comp);
        }
      }
    }
    return indices;
  }
};

TEST_F(VtkWriter, ImageDataPiecesReadAsOneDatasetEqualToTheSerialFile) {
  const SlabCase slabs;
  const fs::path serial = dir_ / "serial.vti";
  write_vti(serial, slabs.grid, slabs.arrays);
  std::vector<json> serial_arrays;  // what VTK reads from the serial file, at the probes too
  for (const DenseArray& array : slabs.arrays)
    serial_arrays.push_back(read_back(serial, array.name, slabs.probes(array.components)).at("array"));
  fs::create_directories(dir_ / "pieces");

  // z ranges as ranks would write them: each piece shares its last plane with the next one. In
  // the last split the last rank owns only the last plane, so its piece is that one plane.
  const std::vector<std::vector<std::pair<int, int>>> splits{
      {{0, 10}}, {{0, 5}, {5, 10}}, {{0, 3}, {3, 7}, {7, 10}}, {{0, 4}, {4, 10}, {10, 10}}};
  for (std::size_t s = 0; s < splits.size(); ++s) {
    SCOPED_TRACE("split " + std::to_string(s) + " into " + std::to_string(splits[s].size()) + " pieces");
    std::vector<VtiPiece> pieces;
    std::vector<std::string> sources;
    for (std::size_t k = 0; k < splits[s].size(); ++k) {
      const auto [z_first, z_last] = splits[s][k];
      std::vector<DenseArray> piece_arrays;
      for (const DenseArray& array : slabs.arrays) piece_arrays.push_back(slab_of(array, slabs.grid, z_first, z_last));
      const std::string source = "pieces/s" + std::to_string(s) + "_" + std::to_string(k) + ".vti";
      write_vti_piece(dir_ / source, slabs.grid, z_first, z_last, piece_arrays);
      // The last piece is named by its absolute path, to be written relative to the .pvti.
      pieces.push_back({.z_first = z_first, .z_last = z_last, .source = k + 1 == splits[s].size() ? (dir_ / source).string() : source});
      sources.push_back(source);
    }
    // The layout holds no values: only names, components and kinds are used.
    std::vector<DenseArray> layout;
    for (const DenseArray& array : slabs.arrays)
      layout.push_back({.name = array.name, .components = array.components, .values = {}, .kind = array.kind});
    const fs::path pvti = dir_ / ("split" + std::to_string(s) + ".pvti");
    write_pvti(pvti, slabs.grid, pieces, layout);

    for (std::size_t a = 0; a < slabs.arrays.size(); ++a) {
      const DenseArray& array = slabs.arrays[a];
      SCOPED_TRACE("array " + array.name);
      const std::string probes = slabs.probes(array.components);
      const json merged = read_back(pvti, array.name, probes);
      expect_grid_matches(merged, slabs.grid);
      EXPECT_TRUE(merged.at("warnings").empty());
      ASSERT_EQ(merged.at("pieces").size(), sources.size());
      for (std::size_t k = 0; k < sources.size(); ++k) EXPECT_EQ(merged.at("pieces")[k].get<std::string>(), sources[k]);
      expect_same_array(merged.at("array"), serial_arrays[a]);
      expect_array_matches(merged, array);  // and both are what was written
    }
  }
  const std::string header = read_bytes(dir_ / "split2.pvti");
  EXPECT_NE(header.find("<PImageData WholeExtent=\"0 6 0 4 0 10\" GhostLevel=\"0\" Origin=\"-1.5 0.25 2\" Spacing=\"0.1 0.1 0.1\">"),
            std::string::npos)
      << header;
  EXPECT_NE(header.find("<PDataArray type=\"Float32\" Name=\"v\" NumberOfComponents=\"3\"/>"), std::string::npos) << header;
  EXPECT_NE(header.find("<PDataArray type=\"Int32\" Name=\"id\" NumberOfComponents=\"1\"/>"), std::string::npos) << header;
  EXPECT_NE(header.find("<Piece Extent=\"0 6 0 4 3 7\" Source=\"pieces/s2_1.vti\"/>"), std::string::npos) << header;
  EXPECT_NE(header.find("<Piece Extent=\"0 6 0 4 7 10\" Source=\"pieces/s2_2.vti\"/>"), std::string::npos) << header;
}

TEST_F(VtkWriter, ImageDataPieceAloneShowsJustItsPlanesInPlace) {
  const SlabCase slabs;
  const fs::path file = dir_ / "middle.vti";
  const DenseArray f = slab_of(slabs.arrays[0], slabs.grid, 3, 7);
  write_vti_piece(file, slabs.grid, 3, 7, {f});
  // As in vtkXMLPImageDataWriter's pieces, WholeExtent is the piece's own extent, so a reader of
  // this file alone gets 5 planes, not the whole grid with the other planes made up.
  EXPECT_NE(read_bytes(file).find("<ImageData WholeExtent=\"0 6 0 4 3 7\" Origin=\"-1.5 0.25 2\""), std::string::npos);
  const json dataset = read_back(file, "f");
  EXPECT_EQ(json_numbers(dataset.at("dims")), (std::vector<double>{7, 5, 5}));
  EXPECT_EQ(json_numbers(dataset.at("origin")), (std::vector<double>{-1.5, 0.25, 2.0}));  // the whole grid's: the extent places it
  EXPECT_EQ(json_number(dataset.at("number_of_points")), 175.0);
  expect_array_matches(dataset, f);
}

TEST_F(VtkWriter, WholeGridPieceIsByteIdenticalToWriteVti) {
  const SlabCase slabs;
  write_vti(dir_ / "serial.vti", slabs.grid, slabs.arrays);
  write_vti_piece(dir_ / "piece.vti", slabs.grid, 0, 10, slabs.arrays);
  EXPECT_EQ(read_bytes(dir_ / "piece.vti"), read_bytes(dir_ / "serial.vti"));
}

// ---- PolyData and collections ------------------------------------------------------------------

TEST_F(VtkWriter, PointSetRoundTripsAsOneVertexCellPerPoint) {
  const std::vector<Vec3> points{{0.1, 0.2, 0.3}, {-1.0, 2.5, 1e-12}, {3.0, -4.0, 5.0}, {1.0 / 3.0, 0.0, -7.25}};
  std::vector<double> distance, normal;
  for (const Vec3& p : points) {
    distance.push_back(norm(p) - 1.0);
    const Vec3 u = normalized(p);
    normal.insert(normal.end(), u.begin(), u.end());
  }
  const std::vector<DenseArray> arrays{
      {.name = "distance", .values = distance},
      {.name = "normal", .components = 3, .values = normal, .kind = DenseArray::Kind::Float32},
      {.name = "index", .values = {0, 1, 2, 3}, .kind = DenseArray::Kind::Int32},
  };
  const fs::path file = dir_ / "points.vtp";
  write_vtp_points(file, points, arrays);

  for (const DenseArray& array : arrays) {
    const json dataset = read_back(file, array.name);
    expect_array_matches(dataset, array);
  }
  const json dataset = read_back(file, "distance");
  EXPECT_EQ(dataset.at("type").get<std::string>(), "PolyData");
  EXPECT_EQ(json_number(dataset.at("number_of_points")), 4.0);
  EXPECT_EQ(json_number(dataset.at("number_of_verts")), 4.0);
  EXPECT_EQ(json_number(dataset.at("number_of_cells")), 4.0);
  EXPECT_EQ(dataset.at("points").at("data_type").get<std::string>(), "double");
  const std::vector<double> xyz = json_numbers(dataset.at("points").at("values"));
  ASSERT_EQ(xyz.size(), 12u);
  for (std::size_t i = 0; i < 12; ++i) EXPECT_EQ(xyz[i], points[i / 3][i % 3]) << "coordinate " << i;
  // VTK's in-memory offsets carry a leading 0: vertex c spans [c, c + 1) and holds point c.
  EXPECT_EQ(json_numbers(dataset.at("verts_connectivity").at("values")), (std::vector<double>{0, 1, 2, 3}));
  EXPECT_EQ(json_numbers(dataset.at("verts_offsets").at("values")), (std::vector<double>{0, 1, 2, 3, 4}));
}

TEST_F(VtkWriter, EmptyPointSetIsReadable) {
  const fs::path file = dir_ / "empty.vtp";
  write_vtp_points(file, {}, {{.name = "distance", .values = {}}});
  const json dataset = read_back(file, "distance");
  EXPECT_EQ(json_number(dataset.at("number_of_points")), 0.0);
  EXPECT_EQ(json_number(dataset.at("array").at("tuples")), 0.0);
}

TEST_F(VtkWriter, PointPiecesReadAsOnePointSetHoldingEveryPiece) {
  // Points of a run split over ranks; the second layout adds a rank that holds no points.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<std::vector<std::size_t>> splits{{4, 3, 5}, {4, 3, 0, 5}};
  fs::create_directories(dir_ / "pieces");
  for (std::size_t s = 0; s < splits.size(); ++s) {
    SCOPED_TRACE("split " + std::to_string(s));
    const std::vector<DenseArray> no_values{{.name = "distance", .values = {}},
                                            {.name = "normal", .components = 3, .values = {}, .kind = DenseArray::Kind::Float32},
                                            {.name = "index", .values = {}, .kind = DenseArray::Kind::Int32}};
    std::vector<Vec3> all_points;
    std::vector<DenseArray> merged = no_values;  // what the merged point set must hold
    std::vector<std::string> sources;
    for (std::size_t k = 0; k < splits[s].size(); ++k) {
      std::vector<Vec3> points;
      std::vector<DenseArray> arrays = no_values;
      for (std::size_t p = 0; p < splits[s][k]; ++p) {
        const double g = static_cast<double>(all_points.size());
        const Vec3 x{0.1 * g, -0.3 + g / 7.0, 1.0 + static_cast<double>(k)};
        points.push_back(x);
        all_points.push_back(x);
        arrays[0].values.push_back(all_points.size() % 5 == 0 ? nan : x[0] + 10.0 * x[1] + 100.0 * x[2]);
        for (std::size_t c = 0; c < 3; ++c) arrays[1].values.push_back(c == 1 && p == 0 ? nan : x[c]);
        arrays[2].values.push_back(g);
      }
      for (std::size_t a = 0; a < arrays.size(); ++a) {
        merged[a].values.insert(merged[a].values.end(), arrays[a].values.begin(), arrays[a].values.end());
      }
      const std::string source = "pieces/s" + std::to_string(s) + "_" + std::to_string(k) + ".vtp";
      write_vtp_points(dir_ / source, points, arrays);
      sources.push_back(source);
    }
    std::vector<std::string> given = sources;
    given.back() = (dir_ / given.back()).string();  // absolute: written relative to the .pvtp
    const fs::path pvtp = dir_ / ("points" + std::to_string(s) + ".pvtp");
    write_pvtp(pvtp, given, merged);  // a layout with values: they are ignored

    const auto total = static_cast<double>(all_points.size());
    for (const DenseArray& array : merged) {
      const json dataset = read_back(pvtp, array.name);
      expect_array_matches(dataset, array);
      EXPECT_EQ(dataset.at("type").get<std::string>(), "PolyData");
      EXPECT_EQ(json_number(dataset.at("number_of_points")), total);
      ASSERT_EQ(dataset.at("pieces").size(), sources.size());
      for (std::size_t k = 0; k < sources.size(); ++k) EXPECT_EQ(dataset.at("pieces")[k].get<std::string>(), sources[k]);
    }
    const json dataset = read_back(pvtp, "distance");
    EXPECT_EQ(json_number(dataset.at("number_of_verts")), total);
    EXPECT_EQ(json_number(dataset.at("number_of_cells")), total);
    EXPECT_EQ(dataset.at("points").at("data_type").get<std::string>(), "double");
    const std::vector<double> xyz = json_numbers(dataset.at("points").at("values"));
    ASSERT_EQ(xyz.size(), 3 * all_points.size());
    for (std::size_t i = 0; i < xyz.size(); ++i) EXPECT_EQ(xyz[i], all_points[i / 3][i % 3]) << "coordinate " << i;
    // Merged vertex cells still hold one point each, in piece order.
    std::vector<double> connectivity, offsets{0.0};
    for (std::size_t p = 0; p < all_points.size(); ++p) {
      connectivity.push_back(static_cast<double>(p));
      offsets.push_back(static_cast<double>(p + 1));
    }
    EXPECT_EQ(json_numbers(dataset.at("verts_connectivity").at("values")), connectivity);
    EXPECT_EQ(json_numbers(dataset.at("verts_offsets").at("values")), offsets);
  }
  const std::string header = read_bytes(dir_ / "points0.pvtp");
  EXPECT_NE(header.find("<PPolyData GhostLevel=\"0\">"), std::string::npos) << header;
  EXPECT_NE(header.find("<PPoints>\n      <PDataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\"/>"), std::string::npos)
      << header;
  EXPECT_NE(header.find("<PDataArray type=\"Float32\" Name=\"normal\" NumberOfComponents=\"3\"/>"), std::string::npos) << header;
  EXPECT_NE(header.find("<Piece Source=\"pieces/s0_2.vtp\"/>"), std::string::npos) << header;
}

TEST_F(VtkWriter, CollectionListsEveryStepWithItsTime) {
  const UniformGrid grid{.dimension = 2, .origin = {0.0, -1.0, 0.0}, .spacing = 0.5, .dims = {3, 2, 1}};
  const std::vector<double> times{0.0, 0.1, 0.25};
  std::vector<std::pair<double, std::string>> entries;
  std::vector<DenseArray> written;
  fs::create_directories(dir_ / "steps");
  for (std::size_t s = 0; s < times.size(); ++s) {
    const double t = times[s];
    DenseArray u{.name = "u", .values = sample(grid, 1, [&](const Vec3& x, int) { return x[0] + t * x[1]; })};
    const std::string name = "steps/u_" + std::to_string(s) + ".vti";
    write_vti(dir_ / name, grid, {u});
    // The last entry is given as an absolute path and must be written relative to the .pvd.
    entries.emplace_back(t, s + 1 == times.size() ? (dir_ / name).string() : name);
    written.push_back(u);
  }
  const fs::path pvd = dir_ / "series.pvd";
  write_pvd(pvd, entries);

  EXPECT_NE(read_bytes(pvd).find("file=\"steps/u_2.vti\""), std::string::npos);
  const json collection = read_back(pvd, "u");
  EXPECT_EQ(collection.at("type").get<std::string>(), "Collection");
  const json& datasets = collection.at("datasets");
  ASSERT_EQ(datasets.size(), times.size());
  for (std::size_t s = 0; s < times.size(); ++s) {
    EXPECT_EQ(json_number(datasets[s].at("timestep")), times[s]);
    EXPECT_EQ(datasets[s].at("dataset_file").get<std::string>(), "steps/u_" + std::to_string(s) + ".vti");
    expect_grid_matches(datasets[s], grid);
    expect_array_matches(datasets[s], written[s]);
  }
}

// ---- rejected input ----------------------------------------------------------------------------

TEST_F(VtkWriter, SizeMismatchThrowsParameterErrorNamingTheArray) {
  const UniformGrid grid{.dimension = 2, .origin = {0.0, 0.0, 0.0}, .spacing = 1.0, .dims = {3, 2, 1}};
  const fs::path file = dir_ / "bad.vti";
  try {
    write_vti(file, grid,
              {{.name = "ok", .values = std::vector<double>(6, 1.0)},
               {.name = "velocity", .components = 3, .values = std::vector<double>(17, 0.0)}});
    FAIL() << "expected ParameterError";
  } catch (const ParameterError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("'velocity'"), std::string::npos) << message;
    EXPECT_NE(message.find("17"), std::string::npos) << message;
    EXPECT_NE(message.find("18"), std::string::npos) << message;
  }
  EXPECT_TRUE(entries().empty()) << "a rejected write must leave nothing behind";

  EXPECT_THROW(write_vtp_points(dir_ / "bad.vtp", {{0, 0, 0}, {1, 1, 1}}, {{.name = "d", .values = {1.0}}}), ParameterError);
  ActiveSet active;
  active.grid = grid;
  active.nodes = {0, 4};
  EXPECT_THROW(write_vti(file, active, {{.name = "phi", .values = {1.0}}}, {0.0}), ParameterError);
  EXPECT_THROW(write_vti(file, active, {{.name = "phi", .values = {1.0, 2.0}}}, {}), ParameterError);
  active.nodes = {0, 6};  // outside the 6-node grid
  EXPECT_THROW(write_vti(file, active, {{.name = "phi", .values = {1.0, 2.0}}}, {0.0}), ParameterError);
  EXPECT_TRUE(entries().empty());
}

TEST_F(VtkWriter, ValuesTheStorageTypeCannotHoldThrowParameterError) {
  const UniformGrid grid{.dimension = 1, .origin = {0.0, 0.0, 0.0}, .spacing = 1.0, .dims = {2, 1, 1}};
  const fs::path file = dir_ / "bad.vti";
  EXPECT_THROW(write_vti(file, grid, {{.name = "id", .values = {1.0, 2.5}, .kind = DenseArray::Kind::Int32}}), ParameterError);
  EXPECT_THROW(write_vti(file, grid, {{.name = "id", .values = {1.0, 3e9}, .kind = DenseArray::Kind::Int32}}), ParameterError);
  EXPECT_THROW(write_vti(file, grid, {{.name = "f", .values = {1.0, 1e300}, .kind = DenseArray::Kind::Float32}}), ParameterError);
  EXPECT_THROW(write_vti(file, grid, {{.name = "f", .values = {1.0, 2.0}}, {.name = "f", .values = {1.0, 2.0}}}), ParameterError);
  EXPECT_THROW(write_vti(file, grid, {{.name = "", .values = {1.0, 2.0}}}), ParameterError);
  UniformGrid bad = grid;
  bad.spacing = 0.0;
  EXPECT_THROW(write_vti(file, bad, {}), ParameterError);
  bad = grid;
  bad.dims = {0, 1, 1};
  EXPECT_THROW(write_vti(file, bad, {}), ParameterError);
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(write_vtp_points(dir_ / "bad.vtp", {{0.0, inf, 0.0}}, {}), ParameterError);
  EXPECT_THROW(write_pvd(dir_ / "bad.pvd", {{std::nan(""), "a.vti"}}), ParameterError);
  EXPECT_TRUE(entries().empty());
}

TEST_F(VtkWriter, PvtiPiecesThatDoNotTileTheGridThrowParameterError) {
  const UniformGrid grid{.dimension = 3, .origin = {0.0, 0.0, 0.0}, .spacing = 1.0, .dims = {3, 2, 11}};
  const std::vector<DenseArray> layout{{.name = "f", .values = {}}};
  const fs::path file = dir_ / "bad.pvti";
  const auto rejects = [&](const std::vector<VtiPiece>& pieces, const std::string& expected_in_message) {
    try {
      write_pvti(file, grid, pieces, layout);
      ADD_FAILURE() << "expected ParameterError for " << expected_in_message;
    } catch (const ParameterError& e) {
      EXPECT_NE(std::string(e.what()).find(expected_in_message), std::string::npos) << e.what();
    }
  };
  rejects({}, "no pieces");
  rejects({{0, 5, "a.vti"}, {5, 10, ""}}, "piece 1 has an empty source");
  rejects({{0, 5, "a.vti"}, {5, 10, "a.vti"}}, "pieces 0 and 1 both name the file 'a.vti'");
  rejects({{0, 5, "a.vti"}, {5, 10, (dir_ / "a.vti").string()}}, "pieces 0 and 1 both name");  // the same file, absolute
  rejects({{0, 5, "a.vti"}, {5, 11, "b.vti"}}, "piece 1 has z-planes 5..11, not a range inside the grid's z-planes 0..10");
  rejects({{-1, 5, "a.vti"}, {5, 10, "b.vti"}}, "piece 0 has z-planes -1..5");
  rejects({{0, 5, "a.vti"}, {6, 5, "b.vti"}, {5, 10, "c.vti"}}, "piece 1 has z-planes 6..5");
  rejects({{1, 5, "a.vti"}, {5, 10, "b.vti"}}, "does not start at z-plane 0");
  rejects({{0, 5, "a.vti"}, {5, 9, "b.vti"}}, "ends before the grid's last z-plane 10");
  rejects({{0, 3, "a.vti"}, {5, 10, "b.vti"}}, "leaves z-planes 4..4");
  rejects({{0, 3, "a.vti"}, {4, 10, "b.vti"}}, "shares no plane with piece 0 (z-planes 0..3)");
  rejects({{0, 3, "a.vti"}, {4, 10, "b.vti"}}, "(here z_first = 3)");
  rejects({{0, 5, "a.vti"}, {3, 10, "b.vti"}}, "overlaps piece 0");
  rejects({{5, 10, "b.vti"}, {0, 5, "a.vti"}}, "does not start at z-plane 0");
  rejects({{0, 5, "a.vti"}, {5, 10, "b.vti"}, {0, 10, "c.vti"}}, "out of order");
  EXPECT_THROW(write_pvti(file, grid, {{0, 10, "a.vti"}}, {{.name = "", .values = {}}}), ParameterError);
  EXPECT_THROW(write_pvti(file, grid, {{0, 10, "a.vti"}}, {{.name = "f", .values = {}}, {.name = "f", .values = {}}}), ParameterError);
  EXPECT_THROW(write_pvti(file, grid, {{0, 10, "a.vti"}}, {{.name = "v", .components = 0, .values = {}}}), ParameterError);
  UniformGrid bad = grid;
  bad.spacing = -1.0;
  EXPECT_THROW(write_pvti(file, bad, {{0, 10, "a.vti"}}, layout), ParameterError);

  // The piece writer: a range outside the grid, or arrays sized for another range.
  const std::vector<DenseArray> two_planes{{.name = "f", .values = std::vector<double>(12, 1.0)}};
  EXPECT_THROW(write_vti_piece(dir_ / "p.vti", grid, 10, 11, two_planes), ParameterError);
  EXPECT_THROW(write_vti_piece(dir_ / "p.vti", grid, -1, 0, two_planes), ParameterError);
  EXPECT_THROW(write_vti_piece(dir_ / "p.vti", grid, 5, 4, two_planes), ParameterError);
  try {
    write_vti_piece(dir_ / "p.vti", grid, 4, 6, two_planes);
    ADD_FAILURE() << "expected ParameterError";
  } catch (const ParameterError& e) {
    EXPECT_NE(std::string(e.what()).find("expected 18 (18 nodes of z-planes 4..6 * 1 components)"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(entries().empty()) << "a rejected write must leave nothing behind";
  // The accepted edge cases, for contrast: a one-plane piece and a one-piece header.
  EXPECT_NO_THROW(write_vti_piece(dir_ / "p.vti", grid, 10, 10, {{.name = "f", .values = std::vector<double>(6, 1.0)}}));
  EXPECT_NO_THROW(write_pvti(file, grid, {{0, 10, "a.vti"}}, layout));
}

TEST_F(VtkWriter, PvtpWithoutUsablePiecesThrowsParameterError) {
  const std::vector<DenseArray> layout{{.name = "d", .values = {}}};
  const fs::path file = dir_ / "bad.pvtp";
  const auto rejects = [&](const std::vector<std::string>& sources, const std::vector<DenseArray>& arrays, const std::string& expected) {
    try {
      write_pvtp(file, sources, arrays);
      ADD_FAILURE() << "expected ParameterError for " << expected;
    } catch (const ParameterError& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
  };
  rejects({}, layout, "no pieces");
  rejects({"a.vtp", ""}, layout, "piece 1 has an empty source");
  rejects({"a.vtp", "b.vtp", "a.vtp"}, layout, "pieces 0 and 2 both name the file 'a.vtp'");
  rejects({"a.vtp"}, {{.name = "", .values = {}}}, "empty name");
  rejects({"a.vtp"}, {{.name = "d", .values = {}}, {.name = "d", .values = {}}}, "two arrays are named 'd'");
  rejects({"a.vtp"}, {{.name = "n", .components = 0, .values = {}}}, "'n' has 0 components");
  EXPECT_TRUE(entries().empty()) << "a rejected write must leave nothing behind";
  EXPECT_NO_THROW(write_pvtp(file, {"a.vtp"}, {}));  // geometry only
}

TEST_F(VtkWriter, MissingDirectoryThrowsOutputErrorWithThePath) {
  const UniformGrid grid{.dimension = 1, .origin = {0.0, 0.0, 0.0}, .spacing = 1.0, .dims = {2, 1, 1}};
  const fs::path file = dir_ / "no_such_dir" / "out.vti";
  try {
    write_vti(file, grid, {{.name = "f", .values = {1.0, 2.0}}});
    FAIL() << "expected OutputError";
  } catch (const OutputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(file.string()), std::string::npos) << message;
    EXPECT_NE(message.find("does not exist"), std::string::npos) << message;
  }
  EXPECT_THROW(write_vtp_points(dir_ / "no_such_dir" / "p.vtp", {}, {}), OutputError);
  EXPECT_THROW(write_pvd(dir_ / "no_such_dir" / "s.pvd", {}), OutputError);
  EXPECT_THROW(write_vti_piece(dir_ / "no_such_dir" / "p.vti", grid, 0, 0, {}), OutputError);
  EXPECT_THROW(write_pvti(dir_ / "no_such_dir" / "s.pvti", grid, {{0, 0, "p.vti"}}, {}), OutputError);
  EXPECT_THROW(write_pvtp(dir_ / "no_such_dir" / "s.pvtp", {"p.vtp"}, {}), OutputError);
  EXPECT_FALSE(fs::exists(dir_ / "no_such_dir"));
}

TEST_F(VtkWriter, TargetThatIsADirectoryThrowsOutputError) {
  fs::create_directories(dir_ / "out.vti");
  try {
    write_vti(dir_ / "out.vti", UniformGrid{}, {});
    FAIL() << "expected OutputError";
  } catch (const OutputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find((dir_ / "out.vti").string()), std::string::npos) << message;
    EXPECT_NE(message.find("is a directory"), std::string::npos) << message;
  }
  EXPECT_TRUE(fs::is_directory(dir_ / "out.vti"));
  EXPECT_EQ(entries().size(), 1u);
}

// ---- AtomicFile --------------------------------------------------------------------------------

TEST_F(AtomicFileTest, LeavesNoFileAndNoTemporaryWhenNotCommitted) {
  const fs::path target = dir_ / "result.vti";
  fs::path temporary;
  try {
    AtomicFile file(target);
    temporary = file.temporary();
    file.stream() << "half of a file";
    ASSERT_TRUE(fs::exists(temporary));
    throw std::runtime_error("interrupted mid-write");
  } catch (const std::runtime_error&) {
  }
  EXPECT_FALSE(temporary.empty());
  EXPECT_FALSE(fs::exists(target));
  EXPECT_FALSE(fs::exists(temporary));
  EXPECT_TRUE(entries().empty());
}

TEST_F(AtomicFileTest, KeepsThePreviousFileWhenNotCommitted) {
  const fs::path target = dir_ / "result.txt";
  {
    AtomicFile file(target);
    file.stream() << "version 1";
    file.commit();
  }
  {
    AtomicFile file(target);
    file.stream() << "version 2, never committed";
  }
  EXPECT_EQ(read_bytes(target), "version 1");
  EXPECT_EQ(entries(), std::vector<std::string>{"result.txt"});
}

TEST_F(AtomicFileTest, TemporaryLivesNextToTargetUntilCommitReplacesIt) {
  const fs::path target = dir_ / "data.bin";
  { std::ofstream(target) << "old"; }
  AtomicFile file(target);
  EXPECT_EQ(file.temporary().parent_path(), target.parent_path());
  const std::string prefix = ".data.bin.tmp." + std::to_string(::getpid()) + ".";
  EXPECT_EQ(file.temporary().filename().string().rfind(prefix, 0), 0u) << file.temporary();
  EXPECT_TRUE(fs::exists(file.temporary()));
  const std::string payload("binary\0\r\n\x01\xff", 11);
  file.stream().write(payload.data(), static_cast<std::streamsize>(payload.size()));
  EXPECT_EQ(read_bytes(target), "old");
  file.commit();
  EXPECT_TRUE(file.committed());
  EXPECT_FALSE(fs::exists(file.temporary()));
  EXPECT_EQ(read_bytes(target), payload);  // binary mode: no newline translation, NUL kept
  EXPECT_THROW(file.commit(), std::logic_error);
}

TEST_F(AtomicFileTest, TwoWritersInOneProcessGetDistinctTemporaries) {
  AtomicFile a(dir_ / "same.txt");
  AtomicFile b(dir_ / "same.txt");
  EXPECT_NE(a.temporary(), b.temporary());
}

TEST_F(AtomicFileTest, UnwritableDirectoryThrowsOutputErrorSayingPermissionDenied) {
  // A read-only directory (r-x for everyone). Root ignores permissions, so as root (CI) the
  // attempt runs in a child process that has dropped to the unprivileged user 'nobody'.
  const fs::path locked = dir_ / "locked";
  fs::create_directories(locked);
  fs::permissions(dir_,
                  fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
  fs::permissions(locked, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read | fs::perms::group_exec |
                              fs::perms::others_read | fs::perms::others_exec);
  const fs::path target = locked / "x.vti";
  // 0: OutputError naming the path and the reason; 1: no error; 2: wrong message; 3: setuid failed.
  auto attempt = [&target]() -> int {
    try {
      AtomicFile file(target);
      return 1;
    } catch (const OutputError& e) {
      const std::string what = e.what();
      return what.find("permission denied") != std::string::npos && what.find(target.string()) != std::string::npos ? 0 : 2;
    }
  };
  int outcome = 0;
  if (::geteuid() != 0) {
    outcome = attempt();
  } else {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0) << "fork failed";
    if (child == 0) {
      if (::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(3);
      ::_exit(attempt());
    }
    int status = 0;
    ::waitpid(child, &status, 0);
    outcome = WIFEXITED(status) ? WEXITSTATUS(status) : 4;
  }
  EXPECT_EQ(outcome, 0) << "1: no error, 2: message lacks 'permission denied' or the path, 3: could not drop root";
  EXPECT_TRUE(fs::is_empty(locked)) << "a temporary was left in the read-only directory";
  fs::permissions(locked, fs::perms::owner_all);
}

TEST_F(AtomicFileTest, EnsureWritableTargetRejectsMissingDirectoryAndDirectoryTarget) {
  EXPECT_NO_THROW(ensure_writable_target(dir_ / "fine.vti"));
  EXPECT_THROW(ensure_writable_target(dir_ / "missing" / "x.vti"), OutputError);
  EXPECT_THROW(ensure_writable_target(dir_), OutputError);
  EXPECT_THROW(ensure_writable_target(""), OutputError);
  { std::ofstream(dir_ / "plain_file") << "x"; }
  EXPECT_THROW(ensure_writable_target(dir_ / "plain_file" / "x.vti"),
               OutputError);  // parent is a file
  EXPECT_EQ(entries(), std::vector<std::string>{"plain_file"});
}

// ---- the oracle itself can fail ----------------------------------------------------------------

TEST_F(ReadVtkScript, ReportsMissingArrayAndCorruptFile) {
  const UniformGrid grid{.dimension = 3, .origin = {0.0, 0.0, 0.0}, .spacing = 1.0, .dims = {4, 4, 4}};
  const fs::path file = dir_ / "g.vti";
  write_vti(file, grid, {{.name = "f", .values = std::vector<double>(64, 1.0)}});
  EXPECT_EQ(run_reader(file, "f").status, 0);

  const ReaderRun missing = run_reader(file, "no_such_array");
  EXPECT_EQ(missing.status, 2) << missing.err;
  EXPECT_NE(missing.err.find("no_such_array"), std::string::npos) << missing.err;

  // Raw appended data cut short: VTK itself reads zeros silently, the script's layout check fails.
  const std::string text = read_bytes(file);
  const fs::path truncated = dir_ / "truncated.vti";
  std::ofstream(truncated, std::ios::binary) << text.substr(0, text.size() - 300);
  const ReaderRun cut = run_reader(truncated, "f");
  EXPECT_EQ(cut.status, 1) << cut.out;
  EXPECT_NE(cut.err.find("truncated"), std::string::npos) << cut.err;

  // A header VTK rejects: the error reported through VTK's output window must fail the script.
  std::string bad_type = text;
  bad_type.replace(bad_type.find("type=\"Float64\""), 14, "type=\"Float99\"");
  const fs::path rejected = dir_ / "rejected.vti";
  std::ofstream(rejected, std::ios::binary) << bad_type;
  const ReaderRun vtk_error = run_reader(rejected, "f");
  EXPECT_EQ(vtk_error.status, 1) << vtk_error.out;
  EXPECT_NE(vtk_error.err.find("Float99"), std::string::npos) << vtk_error.err;
}

TEST_F(ReadVtkScript, PvtiWhosePiecesShareNoPlaneIsNotReadByVtk) {
  // Why write_pvti requires adjacent pieces to share a plane: pieces 0..3 and 4..10 hold every
  // node, yet VTK's reader wants the cells between planes 3 and 4 from some piece and reads nothing.
  const UniformGrid grid{.dimension = 3, .origin = {0.0, 0.0, 0.0}, .spacing = 1.0, .dims = {3, 2, 11}};
  write_vti_piece(dir_ / "a.vti", grid, 0, 3, {{.name = "f", .values = std::vector<double>(24, 1.0)}});
  write_vti_piece(dir_ / "b.vti", grid, 4, 10, {{.name = "f", .values = std::vector<double>(42, 2.0)}});
  write_vti_piece(dir_ / "b_shared.vti", grid, 3, 10, {{.name = "f", .values = std::vector<double>(48, 2.0)}});
  const fs::path shared = dir_ / "shared.pvti";
  write_pvti(shared, grid, {{0, 3, "a.vti"}, {3, 10, "b_shared.vti"}}, {{.name = "f", .values = {}}});
  EXPECT_EQ(run_reader(shared, "f").status, 0);

  std::string text = read_bytes(shared);
  const std::string shared_piece = "<Piece Extent=\"0 2 0 1 3 10\" Source=\"b_shared.vti\"/>";
  ASSERT_NE(text.find(shared_piece), std::string::npos) << text;
  text.replace(text.find(shared_piece), shared_piece.size(), "<Piece Extent=\"0 2 0 1 4 10\" Source=\"b.vti\"/>");
  const fs::path abutting = dir_ / "abutting.pvti";
  std::ofstream(abutting, std::ios::binary) << text;
  const ReaderRun run = run_reader(abutting, "f");
  EXPECT_EQ(run.status, 1) << run.out;
  EXPECT_NE(run.err.find("No available piece provides data"), std::string::npos) << run.err;

  // A missing or truncated piece fails the script too (VTK reads a truncated piece as zeros).
  fs::remove(dir_ / "b_shared.vti");
  const ReaderRun missing = run_reader(shared, "f");
  EXPECT_EQ(missing.status, 1) << missing.out;
  EXPECT_NE(missing.err.find("b_shared.vti does not exist"), std::string::npos) << missing.err;
  const std::string piece = read_bytes(dir_ / "b.vti");
  std::ofstream(dir_ / "b_shared.vti", std::ios::binary) << piece.substr(0, piece.size() - 100);
  const ReaderRun cut = run_reader(shared, "f");
  EXPECT_EQ(cut.status, 1) << cut.out;
  EXPECT_NE(cut.err.find("truncated"), std::string::npos) << cut.err;
}

}  // namespace
}  // namespace nlgeo
