// What `nlgeo sdf` writes is what it computed: the .vti read back by VTK's own reader
// (Debian's python3-vtk9) and the .vdb read back by OpenVDB's io::File, value by value, against
// the same band computed in-process.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include <nlgeo/geometry/boundary_layer.hpp>
#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/mesh_io.hpp>
#include <nlgeo/geometry/vdb_band.hpp>
#include <nlgeo/geometry/vdb_writer.hpp>

#include "tests/test_support.hpp"

namespace nlgeo {
namespace {

using nlgeo_test::read_vtk;

namespace fs = std::filesystem;
using nlohmann::json;

struct CommandResult {
  int status;
  std::string output;
};

CommandResult run(const std::string& command) {
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) throw std::runtime_error("popen failed: " + command);
  std::string out;
  char buffer[4096];
  while (std::fgets(buffer, sizeof buffer, pipe)) out += buffer;
  const int status = ::pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

class BandOutputs : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("nlgeo_band_outputs_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    mesh_ = new TriangleMesh(load_mesh(mesh_file()));
    // The sdf defaults: ε = 3h, constant layer (support 1), band = ε + 2h.
    band_ = new DistanceBand(build_distance_band(*mesh_, {.voxel = kVoxel, .half_width = 5.0 * kVoxel}));
  }
  static void TearDownTestSuite() {
    delete band_;
    delete mesh_;
    fs::remove_all(dir_);
  }
  static std::string mesh_file() { return nlgeo_test::bundled("bob_small.ply").string(); }
  static std::string sdf(const std::string& out, const std::string& report) {
    return std::string(NLGEO_BINARY) + " sdf " + mesh_file() + " --voxel " + std::to_string(kVoxel) +
           " --fields sdf,normal,layer,phase,region --quiet --out " + out + " --report " + report;
  }
  static constexpr double kVoxel = 0.025;
  static inline fs::path dir_;
  static inline TriangleMesh* mesh_ = nullptr;
  static inline DistanceBand* band_ = nullptr;
};

/// Linear node indices to probe: every active node of a sample plus inactive nodes.
std::vector<std::int64_t> probe_nodes(const ActiveSet& active) {
  std::vector<std::int64_t> nodes;
  for (std::size_t a = 0; a < active.size(); a += 37) nodes.push_back(active.nodes[a]);
  for (std::int64_t i = 0; i < active.grid.node_count(); i += 101) nodes.push_back(i);
  return nodes;
}

TEST_F(BandOutputs, VtiHoldsTheBandValuesAndTheSignEverywhere) {
  const fs::path vti = dir_ / "bob.vti", report = dir_ / "bob.json";
  const CommandResult r = run(sdf(vti.string(), report.string()));
  ASSERT_EQ(r.status, 0) << r.output;
  const DistanceBand& band = *band_;
  const UniformGrid& g = band.active.grid;
  const double background = band.vdb_half_width_voxels * kVoxel;
  const BoundaryLayerOptions layer{.kernel = LayerKernel::constant, .epsilon = 3.0 * kVoxel, .sigma = 1.0};
  const std::vector<std::int64_t> nodes = probe_nodes(band.active);

  for (const char* name : {"sdf", "layer", "phase", "region"}) {
    const json j = read_vtk(vti, name, nodes);
    ASSERT_EQ(j["dims"], json({g.dims[0], g.dims[1], g.dims[2]})) << name;
    for (int k = 0; k < 3; ++k) {
      EXPECT_DOUBLE_EQ(j["origin"][k].get<double>(), g.origin[static_cast<std::size_t>(k)]);
      EXPECT_DOUBLE_EQ(j["spacing"][k].get<double>(), kVoxel);
    }
    const std::string type = std::string(name) == "region" ? "int" : std::string(name) == "sdf" ? "double" : "float";
    EXPECT_EQ(j["array"]["data_type"], type) << name;
    const json& at = j["array"]["at"];
    ASSERT_EQ(at.size(), nodes.size());
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      const std::int64_t node = nodes[i];
      const std::int64_t a = band.active.find(g.coord(node));
      const double sign = band.vdb->sign_at(g.coord(node));
      const double s = a >= 0 ? band.s[static_cast<std::size_t>(a)] : sign * background;
      double expected = 0.0;
      if (std::string(name) == "sdf") expected = s;
      if (std::string(name) == "layer") expected = a >= 0 ? boundary_layer(layer, s) : 0.0;
      if (std::string(name) == "phase") expected = a >= 0 ? phase_field(PhaseField::clamp, 3.0 * kVoxel, s) : (sign < 0 ? 1.0 : 0.0);
      if (std::string(name) == "region") expected = a >= 0 ? band.region[static_cast<std::size_t>(a)] : -1.0;
      ASSERT_EQ(at[i][0].get<std::int64_t>(), node);
      if (type == "float") expected = static_cast<double>(static_cast<float>(expected));
      EXPECT_EQ(at[i][1].get<double>(), expected) << name << " at node " << node;  // exact in the stored precision
    }
  }
  const json n = read_vtk(vti, "normal", {3 * band.active.nodes[0], 3 * band.active.nodes[0] + 1, 3 * band.active.nodes[0] + 2});
  EXPECT_EQ(n["array"]["components"], 3);
  for (std::size_t k = 0; k < 3; ++k)
    EXPECT_EQ(n["array"]["at"][k][1].get<double>(), static_cast<double>(static_cast<float>(band.normal[0][k])));

  std::ifstream in(report);
  const json rep = json::parse(in);
  EXPECT_EQ(rep["grid"]["active_nodes"].get<std::size_t>(), band.active.size());
  EXPECT_EQ(rep["parameters"]["sign"], "pseudo-normal");
  EXPECT_GT(rep["area_identity"]["layer_sum"].get<double>(), 0.0);
  EXPECT_TRUE(rep["area_identity"].contains("relative_error_curvature_corrected"));
  EXPECT_TRUE(rep["field_quality"].contains("openvdb_value_error_max_voxels"));
  bool saw_band = false;
  for (const json& stage : rep["stages"]) saw_band |= stage["stage"] == "signed-distance" && stage["status"] == "run";
  EXPECT_TRUE(saw_band);
}

TEST_F(BandOutputs, VtpHoldsExactlyTheBandNodesInOrder) {
  const fs::path vtp = dir_ / "bob.vtp", report = dir_ / "bob_vtp.json";
  const CommandResult r = run(sdf(vtp.string(), report.string()));
  ASSERT_EQ(r.status, 0) << r.output;
  const DistanceBand& band = *band_;
  std::vector<std::int64_t> entries;
  for (std::size_t a = 0; a < band.active.size(); a += 53) entries.push_back(static_cast<std::int64_t>(a));
  const json j = read_vtk(vtp, "sdf", entries);
  EXPECT_EQ(j["type"], "PolyData");
  EXPECT_EQ(j["number_of_points"].get<std::size_t>(), band.active.size());
  EXPECT_EQ(j["number_of_verts"].get<std::size_t>(), band.active.size());
  for (std::size_t i = 0; i < entries.size(); ++i)
    EXPECT_EQ(j["array"]["at"][i][1].get<double>(), band.s[static_cast<std::size_t>(entries[i])]);
  const json region = read_vtk(vtp, "region", entries);
  EXPECT_EQ(region["array"]["data_type"], "int");
  for (std::size_t i = 0; i < entries.size(); ++i)
    EXPECT_EQ(region["array"]["at"][i][1].get<double>(), band.region[static_cast<std::size_t>(entries[i])]);
}

TEST_F(BandOutputs, VdbHoldsTheBandAsALevelSetWithEveryField) {
  const fs::path vdb = dir_ / "bob.vdb", report = dir_ / "bob_vdb.json";
  const CommandResult r = run(sdf(vdb.string(), report.string()));
  ASSERT_EQ(r.status, 0) << r.output;
  const DistanceBand& band = *band_;
  const std::vector<VdbGridInfo> grids = read_vdb_info(vdb);
  std::map<std::string, VdbGridInfo> by_name;
  for (const auto& g : grids) by_name[g.name] = g;
  ASSERT_EQ(by_name.size(), 5u);
  EXPECT_TRUE(by_name.at("sdf").level_set);
  EXPECT_EQ(by_name.at("sdf").type, "Tree_float_5_4_3");
  EXPECT_EQ(by_name.at("normal").type, "Tree_vec3s_5_4_3");
  EXPECT_EQ(by_name.at("region").type, "Tree_int32_5_4_3");
  EXPECT_DOUBLE_EQ(by_name.at("sdf").voxel_size, kVoxel);
  EXPECT_EQ(by_name.at("sdf").active_voxels, static_cast<std::int64_t>(band.active.size()));

  std::vector<Vec3> points;
  std::vector<std::size_t> entries;
  for (std::size_t a = 0; a < band.active.size(); a += 23) {
    points.push_back(band.active.position(a));
    entries.push_back(a);
  }
  const std::vector<double> s = read_vdb_values(vdb, "sdf", points);
  const std::vector<double> region = read_vdb_values(vdb, "region", points);
  const std::vector<double> normal = read_vdb_values(vdb, "normal", points);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::size_t a = entries[i];
    EXPECT_EQ(s[i], static_cast<double>(static_cast<float>(band.s[a])));  // stored as float
    EXPECT_EQ(region[i], band.region[a]);
    for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(normal[3 * i + k], static_cast<double>(static_cast<float>(band.normal[a][k])));
  }
  // Inside/outside survives the export: off the band, the flood-filled tiles carry the sign.
  const ExactDistance exact(*mesh_);
  const BoundingBox box = bounding_box(*mesh_);
  std::vector<Vec3> off_band;
  std::vector<bool> inside;
  for (int k = 0; k < 12; ++k)
    for (int j = 0; j < 12; ++j)
      for (int i = 0; i < 12; ++i) {
        const Vec3 x{box.min[0] + (i + 0.5) / 12.0 * (box.max[0] - box.min[0]) * 1.4 - 0.2 * (box.max[0] - box.min[0]),
                     box.min[1] + (j + 0.5) / 12.0 * (box.max[1] - box.min[1]) * 1.4 - 0.2 * (box.max[1] - box.min[1]),
                     box.min[2] + (k + 0.5) / 12.0 * (box.max[2] - box.min[2]) * 1.4 - 0.2 * (box.max[2] - box.min[2])};
        if (exact.unsigned_distance(x, nullptr, nullptr) < band.vdb_half_width_voxels * kVoxel + kVoxel) continue;
        off_band.push_back(x);
        inside.push_back(exact.inside(x));
      }
  ASSERT_GT(std::count(inside.begin(), inside.end(), true), 5);
  ASSERT_GT(std::count(inside.begin(), inside.end(), false), 5);
  const std::vector<double> tiles = read_vdb_values(vdb, "sdf", off_band);
  for (std::size_t i = 0; i < off_band.size(); ++i) EXPECT_EQ(tiles[i] < 0.0, inside[i]) << "off-band point " << i;
}

}  // namespace
}  // namespace nlgeo
