// End-to-end through the nlgeo executable: `nlgeo check` verdicts on the bundled meshes, the
// bad-input contract of `nlgeo sdf` (docs/design.md section 8: non-zero exit, one "nlgeo: error:" line
// naming the problem, no output or temporary file left behind), a successful run and --help.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "apps/common/scene.hpp"
#include "tests/test_support.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;

using nlgeo_test::bundled;
using nlgeo_test::joined;
using nlgeo_test::lines_of;
using nlgeo_test::listing;
using nlgeo_test::read_bytes;
using nlgeo_test::run_nlgeo;
using nlgeo_test::RunResult;
using nlgeo_test::shell_quote;
using nlgeo_test::write_bytes;

/// A scratch area per test: `inputs/` for generated meshes, `out/` as the (initially empty)
/// output directory whose listing proves nothing was left behind. Removed at scope exit.
class Workspace {
 public:
  Workspace() : dir_("cli"), root_(dir_.path()) {
    fs::create_directories(root_ / "inputs");
    fs::create_directories(root_ / "out");
  }

  fs::path input(const std::string& name) const { return root_ / "inputs" / name; }
  fs::path out_dir() const { return root_ / "out"; }
  fs::path out(const std::string& name) const { return out_dir() / name; }

  /// Runs nlgeo with `args` (each shell-quoted) from the workspace root, capturing both streams.
  RunResult run(const std::vector<std::string>& args) const { return run_nlgeo(root_, args); }

 private:
  nlgeo_test::TempDir dir_;  // removed, with everything in it, at scope exit
  fs::path root_;
};

/// Whether a refusal may follow the "nlgeo sdf: <mesh>, N triangles, ..." echo line, which is
/// printed once the mesh is loaded (checks that need the mesh, or run after it, come later).
enum class Echo { forbidden, allowed };

/// Exit codes of the classes of failure (docs/usage.md, "Exit codes and bad input").
constexpr int kInput = 1, kParameter = 3, kOutput = 4;

/// The refusal contract: the exit code of its class (not a crash), exactly one
/// "nlgeo: error:" line on stderr, last, containing every keyword; the only other stderr line
/// allowed is the echo of the loaded mesh; and the output directory stays empty (no output, no
/// report, no ".name.tmp.*" temporary).
void expect_refusal(const Workspace& ws, const std::vector<std::string>& args, const std::vector<std::string>& keywords, Echo echo,
                    int code = kInput) {
  const RunResult r = ws.run(args);
  EXPECT_EQ(r.exit_code, code) << "stderr: " << r.err;
  const std::vector<std::string> lines = lines_of(r.err);
  ASSERT_FALSE(lines.empty()) << "nothing on stderr";
  if (echo == Echo::forbidden) {
    EXPECT_EQ(lines.size(), 1U) << "stderr: " << r.err;
  }
  int error_lines = 0;
  for (const std::string& line : lines) {
    if (line.rfind("nlgeo: error: ", 0) == 0) {
      ++error_lines;
    } else {
      EXPECT_EQ(line.rfind("nlgeo sdf: ", 0), 0U) << "unexpected stderr line: " << line;
    }
  }
  EXPECT_EQ(error_lines, 1) << "stderr: " << r.err;
  const std::string& error = lines.back();
  EXPECT_EQ(error.rfind("nlgeo: error: ", 0), 0U) << "the error must be the last line: " << r.err;
  for (const std::string& k : keywords) EXPECT_NE(error.find(k), std::string::npos) << "'" << k << "' missing from: " << error;
  EXPECT_TRUE(listing(ws.out_dir()).empty()) << "left in the output directory: " << joined(listing(ws.out_dir()));
}

/// Refusal of a bad mesh file: the message names the file, and nothing is echoed before it.
void expect_mesh_refusal(const Workspace& ws, const fs::path& mesh, std::vector<std::string> keywords) {
  SCOPED_TRACE(mesh.string());
  keywords.push_back(mesh.string());
  expect_refusal(
      ws, {"sdf", mesh.string(), "--voxel", "0.05", "--out", ws.out("field.vti").string(), "--report", ws.out("report.json").string()},
      keywords, Echo::forbidden);
}

/// Refusal of bob_small.ply with these extra options (voxel, fields, output), --report in out/.
void expect_option_refusal(const Workspace& ws, const std::vector<std::string>& options, const std::vector<std::string>& keywords,
                           Echo echo, int code = kParameter) {
  std::vector<std::string> args{"sdf", bundled("bob_small.ply").string(), "--report", ws.out("report.json").string()};
  args.insert(args.end(), options.begin(), options.end());
  expect_refusal(ws, args, keywords, echo, code);
}

nlohmann::json parse_json(const std::string& text) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  EXPECT_FALSE(j.is_discarded()) << "not JSON: " << text.substr(0, 400);
  return j;
}

// ---- nlgeo check ---------------------------------------------------------------------------------

TEST(Cli, CheckReportsSpotAsClosedAndUsable) {
  Workspace ws;
  const RunResult r = ws.run({"check", bundled("spot.obj").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("\"closed\": true"), std::string::npos) << r.out;
  const nlohmann::json j = parse_json(r.out);
  ASSERT_TRUE(j.contains("mesh"));
  EXPECT_EQ(j["mesh"]["closed"], true);
  EXPECT_EQ(j["mesh"]["usable_for_signed_distance"], true);
  EXPECT_EQ(j["mesh"]["triangles"], 5856);
  EXPECT_EQ(j["mesh"]["vertices"], 2930);
  EXPECT_EQ(j["mesh"]["boundary_edges"], 0);
  EXPECT_EQ(r.err.find("error"), std::string::npos) << r.err;
}

TEST(Cli, CheckRejectsNonOrientableMoebiusWithTheReason) {
  Workspace ws;
  const RunResult r = ws.run({"check", bundled("moebius.obj").string()});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  const std::vector<std::string> lines = lines_of(r.err);
  ASSERT_EQ(lines.size(), 1U) << r.err;
  EXPECT_EQ(lines[0].rfind("nlgeo: error: ", 0), 0U) << r.err;
  EXPECT_NE(lines[0].find("non-orientable"), std::string::npos) << r.err;
  EXPECT_NE(lines[0].find("moebius.obj"), std::string::npos) << r.err;
  // The diagnostics are still printed, and agree with the verdict.
  const nlohmann::json j = parse_json(r.out);
  EXPECT_EQ(j["mesh"]["usable_for_signed_distance"], false);
  EXPECT_EQ(j["mesh"]["closed"], false);
  EXPECT_EQ(j["mesh"]["triangles"], 448);
}

TEST(Cli, CheckAcceptsOpenSphereWithHoleAndCountsItsNineBoundaryEdges) {
  Workspace ws;
  const RunResult r = ws.run({"check", bundled("sphereWithHole.stl").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = parse_json(r.out);
  EXPECT_EQ(j["mesh"]["closed"], false);
  EXPECT_EQ(j["mesh"]["usable_for_signed_distance"], true);
  EXPECT_EQ(j["mesh"]["boundary_edges"], 9);
  EXPECT_EQ(j["mesh"]["triangles"], 285);
  EXPECT_EQ(r.err.find("error"), std::string::npos) << r.err;
}

TEST(Cli, CheckReportsHolesWithTheirPlaceAndRepairFillsAndSavesThem) {
  Workspace ws;
  const RunResult r = ws.run({"check", bundled("sphereWithHole.stl").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json holes = parse_json(r.out)["mesh"]["holes"];
  ASSERT_EQ(holes.size(), 3U) << holes.dump();  // three missing triangles, touching at two vertices
  for (const nlohmann::json& h : holes) {
    EXPECT_EQ(h["boundary_edges"], 3);
    EXPECT_LT(h["centroid"][2].get<double>(), 0.2) << "by the sphere's pole at z = 0";
    EXPECT_GT(h["span"].get<double>(), 0.0);
  }
  const fs::path saved = ws.out("filled.obj");
  const RunResult repaired = ws.run({"check", bundled("sphereWithHole.stl").string(), "--repair", "--save", saved.string()});
  ASSERT_EQ(repaired.exit_code, 0) << repaired.err;
  const nlohmann::json j = parse_json(repaired.out);
  EXPECT_EQ(j["repairs"]["holes_filled"], 3) << j["repairs"].dump();
  EXPECT_EQ(j["mesh"]["closed"], true);
  EXPECT_FALSE(j["changes"].empty());
  const RunResult again = ws.run({"check", saved.string()});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(parse_json(again.out)["mesh"]["closed"], true) << "the saved mesh is the repaired one";
}

TEST(Cli, CheckReportsDegenerateFacesAndThinFeaturesWithTheirPlace) {
  Workspace ws;
  const RunResult spider = ws.run({"check", bundled("Spider_binary.stl").string(), "--no-self-intersections"});
  ASSERT_EQ(spider.exit_code, 0) << spider.err;
  const nlohmann::json m = parse_json(spider.out)["mesh"];
  EXPECT_EQ(m["degenerate_faces"], 56);
  EXPECT_EQ(m["degenerate_faces_at"].size(), 16U) << "the first 16, with their centroids";
  // Two plates 0.02 apart (a gap) and a plate 0.03 thick (a wall), against a horizon of 0.05. A
  // ridge node lies off the middle by up to a voxel: widths come out at most the true one.
  const std::string obj = nlgeo_test::boxes_obj({{0, 0, 0, 1, 1, 0.3}, {0, 0, 0.32, 1, 1, 0.6}, {0, 1.2, 0, 1, 2, 0.03}});
  const fs::path plates = ws.input("plates.obj");
  nlgeo_test::write_bytes(plates, obj);
  const RunResult r = ws.run({"check", plates.string(), "--horizon", "0.05"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json thin = parse_json(r.out)["thin_features"];
  EXPECT_EQ(thin["horizon"], 0.05);
  EXPECT_GT(thin["walls"]["ridge_nodes"].get<long>(), 100) << thin.dump();
  EXPECT_GT(thin["walls"]["thickness"].get<double>(), 0.0) << thin.dump();
  EXPECT_LE(thin["walls"]["thickness"].get<double>(), 0.03 + 1e-6) << thin.dump();
  EXPECT_GT(thin["walls"]["where"][1].get<double>(), 1.2) << "in the thin plate";
  EXPECT_GT(thin["gaps"]["ridge_nodes"].get<long>(), 100) << thin.dump();
  EXPECT_GT(thin["gaps"]["width"].get<double>(), 0.0) << thin.dump();
  EXPECT_LE(thin["gaps"]["width"].get<double>(), 0.02 + 1e-6) << thin.dump();
  EXPECT_NEAR(thin["gaps"]["where"][2].get<double>(), 0.31, 0.02) << "between the plates";
}

TEST(Cli, CheckRefusesMissingFile) {
  Workspace ws;
  const RunResult r = ws.run({"check", ws.input("absent.obj").string()});
  EXPECT_EQ(r.exit_code, 1);
  ASSERT_EQ(lines_of(r.err).size(), 1U) << r.err;
  EXPECT_EQ(r.err.rfind("nlgeo: error: ", 0), 0U) << r.err;
  EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

// ---- nlgeo sdf: bad meshes -----------------------------------------------------------------------

TEST(Cli, SdfRefusesMissingFile) {
  Workspace ws;
  expect_mesh_refusal(ws, ws.input("absent.stl"), {"does not exist"});
}

TEST(Cli, SdfRefusesAVoxelTooFineForThisMachineBeforeItAllocates) {
  // plate_holes is in millimetres: --voxel 0.01 asks for 1.3e10 band nodes (over 500 GB).
  Workspace ws;
  const RunResult r = ws.run({"sdf", bundled("plate_holes.STL").string(), "--voxel", "0.01", "--out", ws.out("plate.vti").string()});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("band nodes at voxel 0.01) but"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("use a larger --voxel"), std::string::npos) << r.err;
  EXPECT_TRUE(listing(ws.out_dir()).empty()) << joined(listing(ws.out_dir()));
}

TEST(Cli, SdfRefusesDirectoryAsMesh) {
  Workspace ws;
  fs::create_directory(ws.input("folder.obj"));
  expect_mesh_refusal(ws, ws.input("folder.obj"), {"is a directory"});
}

TEST(Cli, SdfRefusesEmptyFile) {
  Workspace ws;
  write_bytes(ws.input("empty.stl"), "");
  expect_mesh_refusal(ws, ws.input("empty.stl"), {"empty"});
}

TEST(Cli, SdfRefusesTruncatedBinaryStl) {
  Workspace ws;
  const std::string spider = read_bytes(bundled("Spider_binary.stl"));
  write_bytes(ws.input("spider_cut.stl"), spider.substr(0, spider.size() / 3));
  expect_mesh_refusal(ws, ws.input("spider_cut.stl"), {"truncated"});
  // Header starting with "solid": must not be mistaken for ASCII (docs/design.md section 9).
  const std::string plate = read_bytes(bundled("plate_holes.STL"));
  write_bytes(ws.input("plate_cut.stl"), plate.substr(0, plate.size() - 7));
  expect_mesh_refusal(ws, ws.input("plate_cut.stl"), {"truncated"});
}

TEST(Cli, SdfRefusesBinaryStlHeaderClaimingMoreTriangles) {
  Workspace ws;
  std::string bytes = read_bytes(bundled("Spider_binary.stl"));
  const std::uint32_t claimed = 5000;
  std::memcpy(bytes.data() + 80, &claimed, 4);
  write_bytes(ws.input("spider_claims_more.stl"), bytes);
  expect_mesh_refusal(ws, ws.input("spider_claims_more.stl"), {"declares 5000 triangles"});
}

TEST(Cli, SdfRefusesNanCoordinates) {
  Workspace ws;
  write_bytes(ws.input("nan.stl"),
              "solid s\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 nan 0\n"
              "  endloop\n endfacet\nendsolid s\n");
  expect_mesh_refusal(ws, ws.input("nan.stl"), {"non-finite"});
  write_bytes(ws.input("nan.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 NaN\nv 0 0 1\nf 1 2 3\nf 1 2 4\n");
  expect_mesh_refusal(ws, ws.input("nan.obj"), {"non-finite"});
}

TEST(Cli, SdfRefusesInfiniteCoordinates) {
  Workspace ws;
  write_bytes(ws.input("inf.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 -inf\nf 1 2 3\n");
  expect_mesh_refusal(ws, ws.input("inf.obj"), {"non-finite"});
}

TEST(Cli, SdfRefusesZeroAreaFacesOnly) {
  Workspace ws;
  write_bytes(ws.input("flat.obj"), "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 3 2 1\n");
  expect_mesh_refusal(ws, ws.input("flat.obj"), {"zero-area"});
}

TEST(Cli, SdfRefusesNonMeshFile) {
  Workspace ws;
  const std::string text = "This is a README that was renamed by mistake.\nIt has no vertices, no faces, nothing.\n";
  write_bytes(ws.input("readme.obj"), text);
  expect_mesh_refusal(ws, ws.input("readme.obj"), {"no triangles"});
  write_bytes(ws.input("readme.stl"), text);
  expect_mesh_refusal(ws, ws.input("readme.stl"), {"is text but not ASCII STL", "solid"});
  std::string png("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16);
  for (int i = 0; i < 400; ++i) png.push_back(static_cast<char>((i * 37 + 5) % 256));
  write_bytes(ws.input("picture.png"), png);
  expect_mesh_refusal(ws, ws.input("picture.png"), {"cannot read", "supported formats"});
}

TEST(Cli, SdfRefusesNonOrientableMesh) {
  Workspace ws;
  expect_refusal(ws,
                 {"sdf", bundled("moebius.obj").string(), "--voxel", "0.5", "--out", ws.out("moebius.vti").string(), "--report",
                  ws.out("moebius.json").string()},
                 {"non-orientable"}, Echo::allowed);
}

// ---- nlgeo sdf: bad options ----------------------------------------------------------------------

TEST(Cli, SdfRefusesZeroVoxel) {
  Workspace ws;
  expect_option_refusal(ws, {"--voxel", "0", "--out", ws.out("field.vti").string()}, {"voxel size", "positive", "got 0"}, Echo::allowed);
}

TEST(Cli, SdfRefusesNegativeVoxel) {
  Workspace ws;
  expect_option_refusal(ws, {"--voxel", "-1", "--out", ws.out("field.vti").string()}, {"voxel size", "positive", "got -1"}, Echo::allowed);
}

TEST(Cli, SdfRefusesVoxelLargerThanTheMesh) {
  Workspace ws;
  // bob_small's largest extent is 1.856.
  expect_option_refusal(ws, {"--voxel", "5", "--out", ws.out("field.vti").string()}, {"larger than the mesh", "units"}, Echo::allowed);
}

TEST(Cli, SdfRefusesABandNarrowerThanTheHorizon) {
  Workspace ws;
  expect_option_refusal(ws, {"--voxel", "0.05", "--horizon", "0.3", "--band", "0.2", "--out", ws.out("field.vti").string()},
                        {"band half-width", "horizon", "--band"}, Echo::allowed);
}

TEST(Cli, SdfBandCoversTheLargerOfLayerAndHorizon) {
  Workspace ws;
  for (const auto& [horizon, expected] : std::vector<std::pair<std::string, double>>{{"0", 0.25}, {"0.3", 0.4}}) {
    const RunResult r = ws.run({"sdf", bundled("bob_small.ply").string(), "--voxel", "0.05", "--horizon", horizon, "--fields", "sdf",
                                "--quiet", "--report", ws.out("r.json").string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::ifstream in(ws.out("r.json"));
    const nlohmann::json j = nlohmann::json::parse(in);
    // Layer: epsilon = 3h = 0.15 with support 1; band = max(0.15, horizon) + 2h.
    EXPECT_NEAR(j["parameters"]["band_half_width"].get<double>(), expected, 1e-12) << "horizon " << horizon;
  }
}

TEST(Cli, SdfReadsTheMeshAsItsSmoothSurfaceWhenAsked) {
  // The torus mesh: flat by default (the distance to the mesh itself), the smooth surface through
  // its vertices with --surface smooth; the area identity then holds against that surface's area.
  Workspace ws;
  std::vector<nlohmann::json> reports;
  for (const char* surface : {"flat", "smooth"}) {
    const RunResult r = ws.run({"sdf", bundled("torus.obj").string(), "--voxel", "0.04", "--surface", surface, "--fields", "sdf,curvature",
                                "--quiet", "--report", ws.out("r.json").string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::ifstream in(ws.out("r.json"));
    reports.push_back(nlohmann::json::parse(in));
  }
  const auto stage = [](const nlohmann::json& j) {
    for (const auto& s : j["stages"])
      if (s["stage"] == "smooth-surface") return s;
    return nlohmann::json();
  };
  EXPECT_EQ(stage(reports[0])["status"], "skipped");
  ASSERT_EQ(stage(reports[1])["status"], "run");
  const double flat_area = reports[0]["area_identity"]["mesh_area"], smooth_area = reports[1]["area_identity"]["mesh_area"];
  EXPECT_EQ(smooth_area, stage(reports[1])["area"].get<double>());
  EXPECT_GT(smooth_area, flat_area * 1.001);  // the facets cut the tube's chords: the polyhedron's area is smaller
  EXPECT_LT(std::abs(reports[1]["area_identity"]["relative_error_curvature_corrected"].get<double>()), 0.01);
  const RunResult bad = ws.run({"sdf", bundled("torus.obj").string(), "--voxel", "0.04", "--surface", "smooth", "--backend", "vdb"});
  EXPECT_EQ(bad.exit_code, 3);
  EXPECT_NE(bad.err.find("--backend exact"), std::string::npos) << bad.err;
}

TEST(Cli, SdfRepairsADirtyMeshFirstWhenAsked) {
  Workspace ws;
  const RunResult r = ws.run({"sdf", bundled("Spider_binary.stl").string(), "--voxel", "0.1", "--repair", "--fields", "sdf", "--quiet",
                              "--report", ws.out("r.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream in(ws.out("r.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["repairs"]["removed_degenerate_faces"], 56);
  EXPECT_EQ(j["repairs"]["flipped_triangles"], 4);
  EXPECT_EQ(j["mesh"]["orientation_conflicts"], 0);  // the check describes the repaired mesh
  EXPECT_EQ(j["mesh"]["degenerate_faces"], 0);
}

TEST(Cli, SdfRefusesUnknownFieldsValue) {
  Workspace ws;
  expect_option_refusal(ws, {"--voxel", "0.05", "--fields", "sdf,temperature", "--out", ws.out("field.vti").string()},
                        {"unknown field 'temperature'", "sdf, normal"}, Echo::allowed);
}

TEST(Cli, SdfRefusesOutputExtensionOtherThanVtiOrVdb) {
  Workspace ws;
  for (const char* name : {"field.vtk", "field.png", "field"}) {
    SCOPED_TRACE(name);
    // Refused before the mesh is even loaded, so nothing is echoed.
    expect_option_refusal(ws, {"--voxel", "0.05", "--out", ws.out(name).string()}, {".vti", ".vdb", name}, Echo::forbidden);
  }
}

TEST(Cli, SdfRefusesMissingOutputDirectory) {
  Workspace ws;
  const fs::path missing = ws.out("no_such_dir") / "field.vti";
  expect_option_refusal(ws, {"--voxel", "0.05", "--out", missing.string()}, {"does not exist", "mkdir -p", "no_such_dir"}, Echo::forbidden,
                        kOutput);
  // A missing report directory is refused the same way, and the field is not written either.
  const fs::path missing_report = ws.out("no_such_dir") / "report.json";
  expect_refusal(ws,
                 {"sdf", bundled("bob_small.ply").string(), "--voxel", "0.05", "--out", ws.out("field.vti").string(), "--report",
                  missing_report.string()},
                 {"does not exist", "no_such_dir"}, Echo::forbidden, kOutput);
}

// ---- nlgeo sdf: success, help ---------------------------------------------------------------------

TEST(Cli, SdfWritesVtiAndAParsableReportAndNothingElse) {
  Workspace ws;
  const fs::path vti = ws.out("bob.vti");
  const fs::path report = ws.out("bob.json");
  const RunResult r =
      ws.run({"sdf", bundled("bob_small.ply").string(), "--voxel", "0.05", "--out", vti.string(), "--report", report.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find("nlgeo: error"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("wrote " + vti.string()), std::string::npos) << r.err;
  ASSERT_TRUE(fs::is_regular_file(vti));
  ASSERT_TRUE(fs::is_regular_file(report));
  EXPECT_EQ(listing(ws.out_dir()).size(), 2U) << "temporaries left: " << joined(listing(ws.out_dir()));

  const std::string vti_text = read_bytes(vti);
  EXPECT_NE(vti_text.find("<VTKFile"), std::string::npos);
  EXPECT_NE(vti_text.find("ImageData"), std::string::npos);
  for (const char* field : {"\"sdf\"", "\"normal\"", "\"layer\"", "\"phase\"", "\"region\""})
    EXPECT_NE(vti_text.find(field), std::string::npos) << field;

  const nlohmann::json j = parse_json(read_bytes(report));
  ASSERT_TRUE(j.is_object());
  EXPECT_EQ(j["mesh"]["triangles"], 500);
  EXPECT_EQ(j["mesh"]["closed"], true);
  EXPECT_DOUBLE_EQ(j["parameters"]["voxel"].get<double>(), 0.05);
  EXPECT_DOUBLE_EQ(j["grid"]["spacing"].get<double>(), 0.05);
  EXPECT_EQ(j["output"], vti.string());
  EXPECT_GT(j["grid"]["active_nodes"].get<double>(), 0.0);
  ASSERT_TRUE(j["stages"].is_array());
  bool output_stage_ran = false;
  for (const auto& stage : j["stages"]) output_stage_ran |= stage["stage"] == "output" && stage["status"] == "run";
  EXPECT_TRUE(output_stage_ran);
  EXPECT_TRUE(j.contains("area_identity"));
  EXPECT_TRUE(j.contains("total_seconds"));
}

TEST(Cli, HelpExitsZeroAndMentionsVoxel) {
  Workspace ws;
  const RunResult top = ws.run({"--help"});
  EXPECT_EQ(top.exit_code, 0);
  EXPECT_NE(top.out.find("sdf"), std::string::npos) << top.out;
  EXPECT_NE(top.out.find("check"), std::string::npos) << top.out;
  EXPECT_NE(top.out.find("--voxel"), std::string::npos) << top.out;  // the example run
  const RunResult sdf = ws.run({"sdf", "--help"});
  EXPECT_EQ(sdf.exit_code, 0);
  EXPECT_NE(sdf.out.find("--voxel"), std::string::npos) << sdf.out;
  EXPECT_NE(sdf.out.find("--out"), std::string::npos) << sdf.out;
  EXPECT_NE(sdf.out.find("--fields"), std::string::npos) << sdf.out;
}

// ---- nlgeo verify --------------------------------------------------------------------------------

TEST(Cli, VerifyPrintsATableAndWritesTheSameNumbersAsJson) {
  Workspace ws;
  const RunResult r = ws.run({"verify", "example1", "--quick", "--json", ws.out("verify.json").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("Example 1"), std::string::npos) << r.out;
  const nlohmann::json j = parse_json(read_bytes(ws.out("verify.json")));
  ASSERT_TRUE(j.is_array());
  ASSERT_GE(j.size(), 6U);
  for (const auto& rec : j) {
    for (const char* key : {"example", "formulation", "dimension", "eps", "delta", "h", "dx_over_eps", "moment_correction", "l1", "l2",
                            "linf", "order_l1", "order_l2", "order_linf"})
      EXPECT_TRUE(rec.contains(key)) << key;
  }
  // the vc-local L1 error against u is ε²/3 and its observed order 2 (the table shows the same)
  bool found = false;
  for (const auto& rec : j)
    if (rec["formulation"] == "vc-local" && rec["reference"] == "u" && std::abs(rec["eps"].get<double>() - 0.05) < 1e-12) {
      EXPECT_NEAR(rec["l1"].get<double>(), 0.05 * 0.05 / 3.0, 0.02 * 0.05 * 0.05 / 3.0);
      EXPECT_NEAR(rec["order_l1"].get<double>(), 2.0, 0.05);
      found = true;
    }
  EXPECT_TRUE(found);
}

TEST(Cli, VerifyRefusesAnUnknownStudy) {
  Workspace ws;
  const RunResult r = ws.run({"verify", "example9"});
  EXPECT_EQ(r.exit_code, kParameter);
  EXPECT_NE(r.err.find("unknown verification 'example9'"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::is_empty(ws.out_dir()));
}

}  // namespace

namespace {

// ---- Defaults that work together, and the warnings solve gives --------------------------------

TEST(Cli, EveryBackendAndSignRunsWithTheDefaultFields) {
  // `--backend vdb` with the default --fields used to fail: "the region field needs closest
  // triangles". The default field set follows the backend.
  Workspace ws;
  for (const char* mesh : {"sphereWithHole.stl", "bob_small.ply"})
    for (const char* backend : {"exact", "vdb"})
      for (const char* sign : {"auto", "vdb", "winding"}) {
        SCOPED_TRACE(std::string(mesh) + " " + backend + " " + sign);
        const fs::path report = ws.out("r.json");
        const RunResult r = ws.run({"sdf", bundled(mesh).string(), "--voxel", "0.1", "--backend", backend, "--sign", sign, "--quiet",
                                    "--out", ws.out("f.vti").string(), "--report", report.string()});
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const nlohmann::json j = nlohmann::json::parse(read_bytes(report));
        const auto fields = j["parameters"]["fields"].get<std::vector<std::string>>();
        EXPECT_EQ(std::count(fields.begin(), fields.end(), "region"), std::string(backend) == "exact" ? 1 : 0);
      }
  // Asked for explicitly, a field the backend cannot give is refused with the fix.
  fs::remove(ws.out("f.vti"));
  fs::remove(ws.out("r.json"));
  expect_refusal(ws, {"sdf", bundled("bob_small.ply").string(), "--voxel", "0.1", "--backend", "vdb", "--fields", "curvature"},
                 {"curvature field", "--backend exact"}, Echo::allowed, kParameter);
}

TEST(Cli, SdfOrientsAnInwardWoundBoxAndSaysSo) {
  Workspace ws;
  std::string obj;
  const auto box = [](std::string& text, double x0, int base, bool inward_first8) {
    for (int k = 0; k < 8; ++k)
      text += "v " + std::to_string(k & 1 ? x0 + 1 : x0) + " " + std::to_string(k & 2 ? 1 : 0) + " " + std::to_string(k & 4 ? 1 : 0) + "\n";
    const auto& f = nlgeo_test::kBoxTriangles;
    for (int t = 0; t < 12; ++t) {
      const bool in = inward_first8 && t < 8;
      text += "f " + std::to_string(base + f[t][0] + 1) + " " + std::to_string(base + f[t][in ? 2 : 1] + 1) + " " +
              std::to_string(base + f[t][in ? 1 : 2] + 1) + "\n";
    }
  };
  box(obj, 0.0, 0, false);
  box(obj, 1.5, 8, true);
  write_bytes(ws.input("boxes.obj"), obj);
  std::string good;
  box(good, 0.0, 0, false);
  box(good, 1.5, 8, false);
  write_bytes(ws.input("good.obj"), good);
  const fs::path report = ws.out("r.json");
  const RunResult r = ws.run({"sdf", ws.input("boxes.obj").string(), "--voxel", "0.05", "--report", report.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("nlgeo: warning: reversed 8 triangles"), std::string::npos) << r.err;
  const nlohmann::json j = nlohmann::json::parse(read_bytes(report));
  EXPECT_EQ(j["preparation"]["oriented_triangles"], 8);
  EXPECT_EQ(j["field_quality"]["sign_method"], "pseudo-normal");
  // The field is the correctly wound file's: the same layer sum, both boxes' (one box gives half).
  const fs::path good_report = ws.out("good.json");
  ASSERT_EQ(ws.run({"sdf", ws.input("good.obj").string(), "--voxel", "0.05", "--report", good_report.string()}).exit_code, 0);
  const nlohmann::json g = nlohmann::json::parse(read_bytes(good_report));
  EXPECT_EQ(g["preparation"]["oriented_triangles"], 0);
  EXPECT_DOUBLE_EQ(j["area_identity"]["layer_sum"].get<double>(), g["area_identity"]["layer_sum"].get<double>());
  EXPECT_NEAR(j["area_identity"]["mesh_area"].get<double>(), 12.0, 1e-9);
}

TEST(Cli, SdfWarnsAboutWallsThinnerThanTheLayerAsSolveDoes) {
  // The CAD plate (12.7 mm thick) at a voxel of 4 mm: ε = 12 reaches across it. sdf used to
  // report an area identity off by -44% without a word.
  Workspace ws;
  const fs::path report = ws.out("r.json");
  const RunResult r = ws.run({"sdf", bundled("plate_holes.STL").string(), "--voxel", "4", "--report", report.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("nlgeo: warning: the part has walls thinner than 2 x 12 = 24"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--voxel below"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("nlgeo: warning: the boundary layer sums to"), std::string::npos) << r.err;
  const nlohmann::json j = nlohmann::json::parse(read_bytes(report));
  EXPECT_EQ(j["warnings"].size(), 2U) << j["warnings"].dump();
  // With epsilon below the half thickness the plate is resolved: no warning.
  const RunResult fine =
      ws.run({"sdf", bundled("plate_holes.STL").string(), "--voxel", "2", "--epsilon", "4", "--report", report.string()});
  ASSERT_EQ(fine.exit_code, 0) << fine.err;
  EXPECT_EQ(fine.err.find("nlgeo: warning"), std::string::npos) << fine.err;
}

TEST(Cli, SdfStoppedBySigtermExits143AndWritesNothing) {
  Workspace ws;
  const fs::path vti = ws.out("plate.vti"), report = ws.out("plate.json"), err = ws.out("../stderr.txt");
  const std::string command = "exec " + nlgeo_test::shell_quote(NLGEO_BINARY) + " sdf " +
                              nlgeo_test::shell_quote(bundled("plate_holes.STL").string()) + " --voxel 0.6 --out " +
                              nlgeo_test::shell_quote(vti.string()) + " --report " + nlgeo_test::shell_quote(report.string()) + " 2>" +
                              nlgeo_test::shell_quote(err.string());
  const char* argv[] = {"/bin/sh", "-c", command.c_str(), nullptr};
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, "/bin/sh", nullptr, nullptr, const_cast<char* const*>(argv), environ), 0);
  const auto start = std::chrono::steady_clock::now();
  while (read_bytes(err).find("triangles, voxel") == std::string::npos &&
         std::chrono::steady_clock::now() - start < std::chrono::seconds(30))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // in the band or the exact distances
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed instead of exiting cleanly: " << read_bytes(err);
  EXPECT_EQ(WEXITSTATUS(status), 143) << read_bytes(err);
  EXPECT_NE(read_bytes(err).find("nlgeo: error: interrupted by SIGTERM"), std::string::npos) << read_bytes(err);
  EXPECT_TRUE(listing(ws.out_dir()).empty()) << "left in the output directory: " << joined(listing(ws.out_dir()));
}

TEST(Cli, TwoSolidStlWithFacesWoundAgainstTheirNeighboursIsOrientedNotRefused) {
  // A CAD export: two `solid` bodies in one ASCII STL, each closed, a few faces of each wound
  // the wrong way (6 edges per flipped face pair). It was refused: "encloses no volume".
  Workspace ws;
  const auto& f = nlgeo_test::kBoxTriangles;
  std::string stl;
  for (int body = 0; body < 2; ++body) {
    const double x0 = 1.5 * body;
    auto corner = [&](int k) {
      return std::to_string(k & 1 ? x0 + 1 : x0) + " " + std::to_string(k & 2 ? 1 : 0) + " " + std::to_string(k & 4 ? 1 : 0);
    };
    stl += "solid body" + std::to_string(body) + "\n";
    for (int t = 0; t < 12; ++t) {
      const bool wrong = t == 2 || t == 7;  // two faces of each body, not neighbours of each other
      stl += "facet normal 0 0 0\nouter loop\nvertex " + corner(f[t][0]) + "\nvertex " + corner(f[t][wrong ? 2 : 1]) + "\nvertex " +
             corner(f[t][wrong ? 1 : 2]) + "\nendloop\nendfacet\n";
    }
    stl += "endsolid body" + std::to_string(body) + "\n";
  }
  write_bytes(ws.input("two_solids.stl"), stl);
  const RunResult check = ws.run({"check", ws.input("two_solids.stl").string()});
  EXPECT_EQ(check.exit_code, 0) << check.err;
  const nlohmann::json c = parse_json(check.out);
  EXPECT_EQ(c["mesh"]["orientation"]["rewound_triangles"], 4);
  EXPECT_EQ(c["mesh"]["regions"].size(), 2U);
  const fs::path report = ws.out("r.json");
  const RunResult sdf = ws.run({"sdf", ws.input("two_solids.stl").string(), "--voxel", "0.05", "--report", report.string()});
  ASSERT_EQ(sdf.exit_code, 0) << sdf.err;
  EXPECT_NE(sdf.err.find("nlgeo: warning: reversed 4 triangles"), std::string::npos) << sdf.err;
  const nlohmann::json j = nlohmann::json::parse(read_bytes(report));
  EXPECT_EQ(j["repairs"]["oriented_triangles"], 4);
  EXPECT_EQ(j["field_quality"]["sign_method"], "pseudo-normal");
}

}  // namespace

TEST(Cli, SolveHelpListsEveryScenesKey) {
  // `nlgeo solve --help` ends with the scene's keys, table by table, from the key tables.
  Workspace ws;
  const RunResult r = ws.run({"solve", "--help"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const nlgeo::app::SceneKey& k : nlgeo::app::scene_keys()) {
    const std::size_t table = r.out.find("[" + k.table + "]");
    ASSERT_NE(table, std::string::npos) << k.table << "\n" << r.out;
    const std::string line = r.out.substr(table, r.out.find('\n', table) - table);
    EXPECT_NE((line + ",").find(" " + k.key + ","), std::string::npos) << k.key << " missing from: " << line;
  }
}
