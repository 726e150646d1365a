// End-to-end `nlgeo solve`: every example scene of data/scenes/ at the coarse end of its study, the
// planner's skipping as report.json records it, per-region fluxes and balances against exact
// identities, VTK output read back by VTK itself, dirty meshes, and the bad-input contract (one
// "nlgeo: error:" line naming file, line and key; exit 1; nothing left in the output directory),
// including an interrupted run.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/mesh_io.hpp>

#include "apps/common/planner.hpp"
#include "apps/common/scene.hpp"
#include "apps/common/terminal_progress.hpp"
#include "tests/test_support.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using nlgeo_test::boxes_obj;
using nlgeo_test::bundled;
using nlgeo_test::joined;
using nlgeo_test::lines_of;
using nlgeo_test::listing;
using nlgeo_test::read_bytes;
using nlgeo_test::read_vtk;
using nlgeo_test::run_nlgeo;
using nlgeo_test::RunResult;
using nlgeo_test::TempDir;
using nlohmann::json;

fs::path scene_file(const std::string& name) { return fs::path(NLGEO_SOURCE_DIR) / "data" / "scenes" / name; }

/// Runs `nlgeo solve SCENE --out DIR --quiet ARGS...`.
RunResult solve(const TempDir& dir, const fs::path& scene, const std::vector<std::string>& extra) {
  std::vector<std::string> args{"solve", scene.string(), "--out", (dir.path() / "out").string(), "--quiet"};
  args.insert(args.end(), extra.begin(), extra.end());
  return run_nlgeo(dir.path(), args);
}

json report_of(const TempDir& dir) { return json::parse(read_bytes(dir.path() / "out" / "report.json")); }

const json& stage(const json& report, const std::string& name) {
  for (const json& s : report["stages"])
    if (s["stage"] == name) return s;
  throw std::runtime_error("no stage " + name);
}

/// Exit codes of the classes of failure (docs/usage.md, "Exit codes and bad input").
constexpr int kInput = 1, kParameter = 3, kOutput = 4;

/// The refusal contract: the exit code of its class, one error line (last) containing each
/// keyword, output dir empty.
void expect_refusal(const TempDir& dir, const RunResult& r, const std::vector<std::string>& keywords, int code = kParameter) {
  EXPECT_EQ(r.exit_code, code) << r.err;
  const std::vector<std::string> lines = lines_of(r.err);
  ASSERT_EQ(lines.size(), 1U) << r.err;
  EXPECT_EQ(lines.back().rfind("nlgeo: error: ", 0), 0U) << r.err;
  for (const std::string& k : keywords) EXPECT_NE(lines.back().find(k), std::string::npos) << "missing '" << k << "' in: " << r.err;
  EXPECT_TRUE(listing(dir.path() / "out").empty()) << "left behind: " << joined(listing(dir.path() / "out"));
}

// ---- the example scenes --------------------------------------------------------------------------

TEST(SolveScenes, DefaultSceneBalancesHeatAndWritesReadableFields) {
  const TempDir dir("solve-default");
  const RunResult r = solve(dir, scene_file("spot_cooling.toml"), {"--set", "discretization.h=0.04"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << "--quiet printed: " << r.err;
  const std::vector<std::string> files = listing(dir.path() / "out");
  EXPECT_EQ(files.size(), 2U) << joined(files);  // solution.vti, report.json; no staging directory
  const json rep = report_of(dir);
  // Steady state: all the heat made inside leaves through the Robin surface (an exact identity of
  // the discrete system up to the CG tolerance), and the source total is 10 |Ω| to the cut cells,
  // with Ω the smooth surface's (the default for a closed mesh), 1.1% more than the polyhedron's.
  const double sources = rep["balance"]["sources"], out = rep["flux"]["*"];
  EXPECT_NEAR(out, -sources, 1e-8 * sources);
  ASSERT_EQ(rep["surface"]["kind"], "smooth");
  EXPECT_NEAR(sources, 10.0 * rep["surface"]["enclosed_volume"].get<double>(), 0.005 * sources);  // measured +0.26%, +0.06% at h/2
  EXPECT_GT(rep["surface"]["enclosed_volume"].get<double>(), 1.005 * rep["mesh"]["enclosed_volume"].get<double>());
  EXPECT_TRUE(rep["solver"]["converged"].get<bool>());
  EXPECT_EQ(rep["parameters"]["discretization"]["delta"].get<double>(), 0.12);  // "3h" at h = 0.04
  const json vti = read_vtk(dir.path() / "out" / "solution.vti", "solution");
  // Heated inside, cooled to 0 outside: 0 < u by the maximum principle; NaN off the points.
  EXPECT_GT(vti["array"]["min"].get<double>(), 0.0);
  EXPECT_GT(vti["array"]["nan_count"].get<long>(), 0);
  EXPECT_EQ(vti["array"]["count"].get<long>() - vti["array"]["nan_count"].get<long>(), rep["points"].get<long>());
  read_vtk(dir.path() / "out" / "solution.vti", "layer");
  read_vtk(dir.path() / "out" / "solution.vti", "sdf");
}

TEST(SolveScenes, ManufacturedSolutionOnAMeshConvergesUnderRefinement) {
  // Coarse end of `bash scripts/refine.sh data/scenes/manufactured_torus.toml ...` (docs/results.md table:
  // L2 5.4e-3, 3.5e-3 at h = 0.05, 0.04, order 1.98, on the mesh's smooth surface, whose own
  // normals the data read, so u* is exact for it and the order is the discretisation's, 2).
  std::vector<double> l2;
  for (const char* h : {"0.05", "0.04"}) {
    const TempDir dir("solve-mms");
    const RunResult r = solve(dir, scene_file("manufactured_torus.toml"), {"--set", std::string("discretization.h=") + h});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json rep = report_of(dir);
    l2.push_back(rep["errors"]["l2"].get<double>());
    EXPECT_EQ(stage(rep, "closest-points")["status"], "run");    // g = ∇u*·n varies along Γ
    EXPECT_LE(rep["solver"]["outer_iterations"].get<int>(), 3);  // g is linear in u: Newton is exact
  }
  const double order = std::log(l2[0] / l2[1]) / std::log(0.05 / 0.04);
  EXPECT_GT(order, 1.5) << "L2 " << l2[0] << " -> " << l2[1];
  EXPECT_LT(l2[1], 5e-3);
}

TEST(SolveScenes, TwoRegionPartReportsBalancedFluxPerRegion) {
  const TempDir dir("solve-plate");
  // The polyhedron, whose facets the expected area below sums (the smooth surface moves it 0.04%).
  const RunResult r = solve(dir, scene_file("plate_two_regions.toml"),
                            {"--set", "discretization.h=2", "--set", "discretization.delta=2.5h", "--set", "geometry.surface=\"flat\""});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json rep = report_of(dir);
  const double holes = rep["flux"]["holes"], outside = rep["flux"]["outside"];
  EXPECT_GT(holes, 0.0);  // the bolts feed the heat the outer faces lose
  EXPECT_NEAR(holes + outside, 0.0, 1e-6 * holes);
  // The flux region's total is g times its area (the layer sums to the area).
  nlgeo::TriangleMesh mesh = nlgeo::load_mesh(bundled("plate_holes.STL"));
  double area_outside = 0.0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const nlgeo::Vec3 n = nlgeo::triangle_area_normal(mesh, static_cast<int>(t));
    const nlgeo::Vec3 c = nlgeo::triangle_centroid(mesh, static_cast<int>(t));
    const bool hole = std::abs(n[2]) < 0.5 * nlgeo::norm(n) && c[0] > 1 && c[0] < 202.2 && c[1] > 1 && c[1] < 303.8;
    if (!hole) area_outside += nlgeo::triangle_area(mesh, static_cast<int>(t));
  }
  EXPECT_NEAR(outside, -0.01 * area_outside, 0.05 * 0.01 * area_outside);
  EXPECT_EQ(stage(rep, "closest-points")["status"], "run");  // data differ by region
  EXPECT_GT(stage(rep, "points")["fixed"].get<long>(), 0);   // the collar inside the holes
  EXPECT_EQ(read_vtk(dir.path() / "out" / "solution.vti", "region")["array"]["data_type"], "int");
}

TEST(SolveScenes, PaperExample3SceneReachesTheSteadyStateToSecondOrder) {
  const TempDir dir("solve-ex3");
  const RunResult r = solve(dir, scene_file("paper_example3.toml"), {});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json rep = report_of(dir);
  EXPECT_TRUE(rep["solver"]["reached_steady"].get<bool>());
  // SPH with the moment correction is O(ε²) in L1 (Fig. 1); ε = 0.05 measures 2.3e-5 = 0.009 ε².
  EXPECT_LT(rep["errors"]["l1"].get<double>(), 0.05 * 0.05 * 0.05);
  EXPECT_NEAR(rep["balance"]["net"].get<double>(), 0.0, 1e-12);
  const json pvd = read_vtk(dir.path() / "out" / "solution.pvd", "solution");
  EXPECT_EQ(pvd["datasets"].size(), 2U);  // output_every = 0: first and last
}

TEST(SolveScenes, OpenMeshLeftOpenIsSolvedWithItsDefectsNamedAndMeasured) {
  // The sphere's three missing triangles, left open: the winding number signs the domain, and
  // the warning names the defects it counts and what lies on their faces.
  const TempDir dir("solve-dirty");
  const RunResult r =
      solve(dir, scene_file("dirty_sphere_with_hole.toml"), {"--set", "discretization.h=0.1", "--set", "geometry.fill_holes=\"none\""});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json rep = report_of(dir);
  const json& d = rep["defects"];
  EXPECT_EQ(d["boundary_edges"].get<long>(), 9);
  EXPECT_EQ(d["holes"].get<long>(), 3);
  EXPECT_EQ(d["sign_method"], "winding-number");
  EXPECT_GT(d["layer_points_on_defect_faces"].get<long>(), 0);
  EXPECT_GT(d["boundary_weight_on_defect_faces"].get<double>(), 0.0);
  EXPECT_LT(d["boundary_weight_on_defect_faces"].get<double>(), 0.2);
  ASSERT_FALSE(rep["warnings"].empty());
  const std::string warning = rep["warnings"][0];
  EXPECT_NE(warning.find("9 boundary edges in 3 holes left open"), std::string::npos) << warning;
  EXPECT_EQ(warning.find("0 self-intersecting"), std::string::npos) << "a defect it did not find is not named: " << warning;
  EXPECT_EQ(stage(rep, "closest-points")["status"], "run");  // to say which points the defects touch
  EXPECT_NEAR(rep["flux"]["*"].get<double>(), -rep["balance"]["sources"].get<double>(), 1e-8 * rep["balance"]["sources"].get<double>());
}

TEST(SolveScenes, OpenMeshHasItsSmallHolesFilledByDefault) {
  const TempDir dir("solve-filled");
  const RunResult r = solve(dir, scene_file("dirty_sphere_with_hole.toml"), {"--set", "discretization.h=0.1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json rep = report_of(dir);
  EXPECT_TRUE(rep["mesh"]["closed"].get<bool>());
  EXPECT_EQ(rep["mesh"]["preparation"]["holes_filled"], 3);
  EXPECT_FALSE(rep.contains("defects")) << rep["defects"].dump();
  EXPECT_EQ(rep["surface"]["kind"], "smooth");
  EXPECT_EQ(stage(rep, "signed-distance")["sign_method"], "pseudo-normal");
  // The patches: the three missing triangles, each its own face again.
  double area = 0.0;
  for (const json& hole : rep["mesh"]["preparation"]["holes"]) {
    EXPECT_EQ(hole["faces"], 1);
    area += hole["area"].get<double>();
  }
  EXPECT_NEAR(area, 0.247984, 1e-5);
}

TEST(SolveScenes, PartsWoundAgainstEachOtherAreOrientedAndNotCalledDefective) {
  // Two boxes, the second wound inward: oriented automatically (one warning saying so), and
  // nothing is left to call a defect.
  const TempDir dir("solve-wound");
  nlgeo::TriangleMesh b = nlgeo::tessellate_box({0.8, 0, 0}, {1.4, 0.5, 0.4});
  for (auto& t : b.triangles) std::swap(t[1], t[2]);
  const nlgeo::TriangleMesh a = nlgeo_test::merge({nlgeo::tessellate_box({0, 0, 0}, {0.6, 0.5, 0.4}), b});
  const fs::path mesh = dir.path() / "boxes.obj";
  nlgeo::save_mesh(mesh, a);
  const fs::path scene = dir.write("boxes.toml", "[geometry]\nmesh = \"" + mesh.string() +
                                                     "\"\n[discretization]\nh = 0.05\n[problem]\nsource = 1\n[[problem.boundary]]\n"
                                                     "type = \"robin\"\nalpha = 1\n");
  const RunResult r = solve(dir, scene, {});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json rep = report_of(dir);
  EXPECT_FALSE(rep.contains("defects")) << rep["defects"].dump();
  ASSERT_EQ(rep["warnings"].size(), 1U) << rep["warnings"].dump();
  EXPECT_NE(rep["warnings"][0].get<std::string>().find("reversed 12 triangles"), std::string::npos) << rep["warnings"][0];
  EXPECT_EQ(rep["mesh"]["orientation_conflicts"], 0) << "the check is of the oriented mesh";
  EXPECT_LT(std::abs(rep["balance"]["relative"].get<double>()), 1e-8);
}

TEST(SolveScenes, SelfIntersectingMeshLosesItsBuriedFacesAndIsSolved) {
  // assimp's spider: 18 overlapping parts, 317 self-intersecting pairs, holes, zero-area faces.
  const TempDir dir("solve-spider");
  const fs::path scene = dir.write("spider.toml", "[geometry]\nmesh = \"" + bundled("Spider_binary.stl").string() +
                                                      "\"\n[discretization]\nh = 0.08\n[problem]\nsource = 1\n[[problem.boundary]]\n"
                                                      "type = \"robin\"\nalpha = 1\n");
  const RunResult r = solve(dir, scene, {});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json rep = report_of(dir);
  EXPECT_GT(rep["mesh"]["buried_triangles_removed"].get<long>(), 0);
  EXPECT_EQ(rep["defects"]["self_intersections"].get<long>(), 317);
  EXPECT_NEAR(rep["flux"]["*"].get<double>(), -rep["balance"]["sources"].get<double>(), 1e-8 * rep["balance"]["sources"].get<double>());
}

TEST(SolveScenes, SmoothNormalsMakeMeshDataInsensitiveToHowTheGridMeetsTheFacets) {
  // Pure Neumann manufactured solution on an 18 432-triangle torus at h = 0.04, the mesh moved by
  // fractions of a voxel. With the facets' own normals in g the error depends on the shift (the
  // facet-to-facet jumps are sampled differently; measured 3.4e-2 … 4.2e-2); with interpolated
  // corner normals it does not (3.02e-2 … 3.17e-2).
  const TempDir dir("solve-normals");
  const fs::path mesh = dir.path() / "torus.obj";
  nlgeo::save_mesh(mesh, nlgeo::tessellate_torus({0.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, 1.0, 0.25, 192, 48));
  const fs::path scene =
      dir.write("torus.toml", "[geometry]\nmesh = \"" + mesh.string() +
                                  "\"\n[discretization]\nh = 0.04\n[problem]\n"
                                  "source = \"4*sin(2*x) + 9*z*cos(3*y)\"\nexact = \"sin(2*x) + z*cos(3*y) + x*y\"\n"
                                  "[[problem.boundary]]\ng = \"(2*cos(2*x) + y)*nx + (-3*z*sin(3*y) + x)*ny + cos(3*y)*nz\"\n");
  std::vector<double> smooth, face;
  for (const char* shift : {"[0, 0, 0]", "[0.01, 0.01, 0.01]", "[0.02, 0, 0.02]"}) {
    for (const char* normals : {"smooth", "face"}) {
      const TempDir run("solve-normals-run");
      const RunResult r = solve(run, scene,
                                {"--set", std::string("geometry.translate=") + shift, "--set", std::string("geometry.normals=") + normals,
                                 "--set", "geometry.surface=\"flat\""});  // the polyhedron's normals, both ways
      ASSERT_EQ(r.exit_code, 0) << r.err;
      (std::string(normals) == "smooth" ? smooth : face).push_back(report_of(run)["errors"]["l2"].get<double>());
    }
  }
  const auto [smin, smax] = std::minmax_element(smooth.begin(), smooth.end());
  const auto [fmin, fmax] = std::minmax_element(face.begin(), face.end());
  EXPECT_LT(*smax / *smin, 1.1) << "smooth normals: " << *smin << " … " << *smax;
  EXPECT_LT(*smax, *fmax) << "face normals: " << *fmin << " … " << *fmax;
}

TEST(SolveScenes, SurfaceThatEnclosesNothingIsRefused) {
  const TempDir dir("solve-moebius");
  const fs::path scene = dir.write("moebius.toml", "[geometry]\nmesh = \"" + bundled("moebius.obj").string() +
                                                       "\"\n[discretization]\nh = 0.05\n[problem]\n[[problem.boundary]]\ng = 0\n");
  expect_refusal(dir, solve(dir, scene, {}), {"cannot define a domain", "non-orientable"}, kInput);
}

TEST(SolveScenes, TransientRunWritesATimeSeries) {
  const TempDir dir("solve-transient");
  const RunResult r =
      solve(dir, scene_file("transient_torus.toml"), {"--set", "discretization.h=0.06", "--set", "discretization.delta=2.5h"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json rep = report_of(dir);
  EXPECT_EQ(stage(rep, "time-series")["status"], "run");
  EXPECT_EQ(stage(rep, "time-series")["frames"].get<int>(), 11);  // steps 0, 2, ..., 20
  EXPECT_EQ(stage(rep, "steady-solve")["status"], "skipped");
  const json pvd = read_vtk(dir.path() / "out" / "solution.pvd", "solution");
  ASSERT_EQ(pvd["datasets"].size(), 11U);
  EXPECT_DOUBLE_EQ(pvd["datasets"][10]["timestep"].get<double>(), 0.4);
  // Warming towards u_inf = 1 from 0: implicit Euler keeps the maximum principle (−L is an
  // M-matrix for a positive kernel), so the maximum grows and stays below 1.
  double previous = -1.0;
  for (const json& frame : pvd["datasets"]) {
    const double max = frame["array"]["max"];
    EXPECT_GE(max, previous);
    EXPECT_LT(max, 1.0);
    previous = max;
  }
  EXPECT_GT(rep["mass"]["final"].get<double>(), rep["mass"]["initial"].get<double>());
}

TEST(SolveScenes, PointOutputHoldsTheGridOutputsValuesAtThePointsAlone) {
  // output.format = "vtp": the same solve writes its fields at the points (VTK PolyData, one
  // vertex each), no array over the box; solution and layer are the .vti's non-NaN values.
  const TempDir grid_dir("solve-format-vti"), point_dir("solve-format-vtp");
  const std::vector<std::string> set{"--set", "discretization.h=0.05", "--set", "output.fields=[\"solution\", \"layer\", \"sdf\"]"};
  ASSERT_EQ(solve(grid_dir, scene_file("manufactured_torus.toml"), set).exit_code, 0);
  std::vector<std::string> as_points = set;
  as_points.insert(as_points.end(), {"--set", "output.format=\"vtp\""});
  const RunResult r = solve(point_dir, scene_file("manufactured_torus.toml"), as_points);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(listing(point_dir.path() / "out"), (std::vector<std::string>{"report.json", "solution.vtp"}));
  const json rep = report_of(point_dir);
  EXPECT_EQ(rep["outputs"]["format"], "vtp");
  EXPECT_EQ(report_of(grid_dir)["outputs"]["format"], "vti");  // auto: the torus's box is small
  // sdf: the points' own (every cell meets Ω: s < h √3 / 2); the .vti has it at every box node.
  const json sdf = read_vtk(point_dir.path() / "out" / "solution.vtp", "sdf");
  EXPECT_EQ(sdf["array"]["tuples"].get<long>(), rep["points"].get<long>());
  EXPECT_LT(sdf["array"]["max"].get<double>(), 0.5 * std::sqrt(3.0) * 0.05);
  for (const char* name : {"solution", "layer"}) {
    const json vtp = read_vtk(point_dir.path() / "out" / "solution.vtp", name);
    const json vti = read_vtk(grid_dir.path() / "out" / "solution.vti", name);
    EXPECT_EQ(vtp["type"], "PolyData");
    EXPECT_EQ(vtp["number_of_points"].get<long>(), rep["points"].get<long>()) << name;
    EXPECT_EQ(vtp["number_of_verts"].get<long>(), rep["points"].get<long>()) << name;
    EXPECT_EQ(vtp["array"]["nan_count"].get<long>(), 0) << name;
    EXPECT_EQ(vtp["array"]["min"], vti["array"]["min"]) << name;
    EXPECT_EQ(vtp["array"]["max"], vti["array"]["max"]) << name;
    EXPECT_NEAR(vtp["array"]["sum"].get<double>(), vti["array"]["sum"].get<double>(), 1e-12 * std::abs(vti["array"]["sum"].get<double>()))
        << name;
  }
}

TEST(SolveScenes, TransientPointOutputWritesAPolyDataSeries) {
  const TempDir dir("solve-transient-vtp");
  const RunResult r = solve(dir, scene_file("transient_torus.toml"),
                            {"--set", "discretization.h=0.06", "--set", "discretization.delta=2.5h", "--set", "output.format=\"vtp\""});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json pvd = read_vtk(dir.path() / "out" / "solution.pvd", "solution");
  ASSERT_EQ(pvd["datasets"].size(), 11U);
  EXPECT_EQ(pvd["datasets"][10]["type"], "PolyData");
  EXPECT_EQ(pvd["datasets"][10]["number_of_points"].get<long>(), report_of(dir)["points"].get<long>());
}

TEST(SolveScenes, EveryBoundaryExpressionReadsTheNormal) {
  // u_inf could read only x, y, z, t: a Robin condition whose ambient depends on the facing (a
  // solar load, or a manufactured u∞ = u* + ∂u*/∂n) had to be written as a flux reading u. On
  // the ball with the default treatment this is the 3D study of `nlgeo verify ball` (L2 1.07e-3
  // at h = 1/16); dropping the normal term from u∞ makes the data wrong by ∂u*/∂n.
  const TempDir dir("solve-normal");
  const std::string ustar = "sin(2*x) + z*cos(3*y) + x*y";
  const std::string dn = "(2*cos(2*x) + y)*nx + (-3*z*sin(3*y) + x)*ny + cos(3*y)*nz";
  auto scene = [&](const std::string& u_inf) {
    return "[geometry]\nshape = \"ball\"\nradius = 0.5\n[discretization]\nh = 0.0625\n[problem]\nsource = \"4*sin(2*x) + 9*z*cos(3*y)\"\n"
           "exact = \"" +
           ustar + "\"\n[[problem.boundary]]\ntype = \"robin\"\nalpha = 1\nu_inf = \"" + u_inf + "\"\n";
  };
  ASSERT_EQ(solve(dir, dir.write("normal.toml", scene(ustar + " + " + dn)), {}).exit_code, 0);
  const double l2 = report_of(dir)["errors"]["l2"];
  EXPECT_LT(l2, 2.0e-3);
  ASSERT_EQ(solve(dir, dir.write("no_normal.toml", scene(ustar)), {}).exit_code, 0);
  EXPECT_GT(report_of(dir)["errors"]["l2"].get<double>(), 20.0 * l2);
  // A fixed value may read the normal of its collar point's closest boundary point too.
  const TempDir value_dir("solve-normal-value");
  const std::string value_scene =
      "[geometry]\nshape = \"ball\"\nradius = 0.5\n[discretization]\nh = 0.0625\n[problem]\n"
      "[[problem.boundary]]\ntype = \"value\"\nvalue = \"nz > 0 ? 1 : 0\"\n[output]\nfields = [\"solution\"]\n";
  ASSERT_EQ(solve(value_dir, value_dir.write("value.toml", value_scene), {}).exit_code, 0);
  const json sol = read_vtk(value_dir.path() / "out" / "solution.vti", "solution");
  EXPECT_LT(sol["array"]["min"].get<double>(), 0.1);
  EXPECT_GT(sol["array"]["max"].get<double>(), 0.9);
}

// ---- the planner -----------------------------------------------------------------------------

nlgeo::app::Scene scene_text(const std::string& text, const std::vector<std::string>& overrides = {}) {
  return nlgeo::app::parse_scene(text, "scene.toml", fs::path(NLGEO_SOURCE_DIR) / "data" / "scenes", overrides);
}

const std::string kBall = "[geometry]\nshape = \"ball\"\nradius = 0.5\n[discretization]\nh = 0.05\n";

TEST(SolveScenes, FaceSplitIsASceneKeyAndOnByDefault) {
  // A box, Robin cooling: the layer is split by face near its edges unless the scene says not.
  const std::string box =
      "[geometry]\nshape = \"box\"\nmin = [0, 0, 0]\nmax = [1, 0.8, 0.7]\n[discretization]\nh = 0.0625\n"
      "[problem]\nsource = 1\n[[problem.boundary]]\ntype = \"robin\"\nalpha = 1\n";
  std::vector<long> terms;
  for (const char* split : {"true", "false"}) {
    const TempDir dir("solve-face-split");
    const RunResult r = solve(dir, dir.write("box.toml", box), {"--set", std::string("discretization.face_split=") + split});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json rep = report_of(dir);
    terms.push_back(stage(rep, "boundary-layer")["face_terms"].get<long>());
    EXPECT_EQ(rep["parameters"]["discretization"]["face_split"].get<bool>(), std::string(split) == "true");
  }
  EXPECT_GT(terms[0], 0);
  EXPECT_EQ(terms[1], 0);
}

TEST(Planner, DistanceOnlySceneBuildsNoOperator) {
  const auto plan = nlgeo::app::make_plan(scene_text(kBall + "[output]\nfields = [\"sdf\", \"layer\"]\n"));
  for (const char* s : {"points", "operator", "boundary-layer", "steady-solve", "time-stepping", "time-series", "diagnostics"}) {
    EXPECT_FALSE(plan.stage(s).run) << s;
  }
  EXPECT_TRUE(plan.stage("output").run);
}

TEST(Planner, OutputsDecideWhatRunsNotTheProblemAlone) {
  // A [problem] whose outputs need no solution used to build the operator and solve anyway.
  const std::string problem = "[problem]\nsource = 1\n[[problem.boundary]]\ntype = \"robin\"\nalpha = 1\n";
  const std::vector<std::string> system_stages{"points", "operator", "boundary-layer"};
  const std::vector<std::string> solution_stages{"steady-solve", "diagnostics"};
  const auto geometry = nlgeo::app::make_plan(scene_text(kBall + problem, {"output.fields=[\"sdf\", \"phase\"]"}));
  for (const auto& s : system_stages) {
    EXPECT_FALSE(geometry.stage(s).run) << s;
    EXPECT_NE(geometry.stage(s).reason.find("output.fields (sdf, phase) needs no solution"), std::string::npos) << geometry.stage(s).reason;
  }
  for (const auto& s : solution_stages) EXPECT_FALSE(geometry.stage(s).run) << s;
  // The band is then the geometry-only one: no 2δ for the consistent layer.
  EXPECT_NEAR(geometry.band_half_width, nlgeo::app::make_plan(scene_text(kBall)).band_half_width, 1e-12);
  const auto layer = nlgeo::app::make_plan(scene_text(kBall + problem, {"output.fields=[\"layer\"]"}));
  for (const auto& s : system_stages) EXPECT_TRUE(layer.stage(s).run) << s;
  for (const auto& s : solution_stages) {
    EXPECT_FALSE(layer.stage(s).run) << s;
    EXPECT_NE(layer.stage(s).reason.find("shows no solution or error"), std::string::npos) << layer.stage(s).reason;
  }
  const auto solution = nlgeo::app::make_plan(scene_text(kBall + problem));
  for (const auto& s : system_stages) EXPECT_TRUE(solution.stage(s).run) << s;
  for (const auto& s : solution_stages) EXPECT_TRUE(solution.stage(s).run) << s;
  const auto transient =
      nlgeo::app::make_plan(scene_text(kBall + problem + "[time]\nmode = \"transient\"\n", {"output.fields=[\"kappa\"]"}));
  EXPECT_FALSE(transient.stage("time-stepping").run);
  EXPECT_FALSE(transient.stage("time-series").run);
}

TEST(SolveReport, ASceneAskedOnlyForTheDistanceRunsAsAGeometryOnlyScene) {
  const TempDir dir("solve-outputs");
  const std::string mesh = "[geometry]\nmesh = \"" + bundled("bob_small.ply").string() + "\"\n[discretization]\nh = 0.05\n";
  const fs::path with_problem = dir.write(
      "p.toml", mesh + "[problem]\nsource = 1\n[[problem.boundary]]\ntype = \"robin\"\nalpha = 1\n[output]\nfields = [\"sdf\"]\n");
  ASSERT_EQ(solve(dir, with_problem, {}).exit_code, 0);
  const json a = report_of(dir);
  const fs::path geometry_only = dir.write("g.toml", mesh + "[output]\nfields = [\"sdf\"]\n");
  ASSERT_EQ(solve(dir, geometry_only, {}).exit_code, 0);
  const json b = report_of(dir);
  for (std::size_t i = 0; i < a["stages"].size(); ++i)
    EXPECT_EQ(a["stages"][i]["status"], b["stages"][i]["status"]) << a["stages"][i].dump();
  EXPECT_EQ(stage(a, "signed-distance")["band_nodes"], stage(b, "signed-distance")["band_nodes"]);
  EXPECT_FALSE(a.contains("solver"));
  EXPECT_TRUE(fs::exists(dir.path() / "out" / "geometry.vti"));
  // The layer alone: the system is built, nothing is solved.
  ASSERT_EQ(solve(dir, with_problem, {"--set", "output.fields=[\"layer\"]"}).exit_code, 0);
  const json c = report_of(dir);
  EXPECT_EQ(stage(c, "boundary-layer")["status"], "run");
  EXPECT_EQ(stage(c, "steady-solve")["status"], "skipped");
  EXPECT_FALSE(c.contains("solver"));
  const json vti = read_vtk(dir.path() / "out" / "geometry.vti", "layer");
  EXPECT_GT(vti["array"]["max"].get<double>(), 0.0);
}

TEST(Planner, ConstantFluxComputesNoClosestPoints) {
  const std::string problem = "[problem]\n[[problem.boundary]]\ntype = \"flux\"\ng = ";
  const auto mesh = "[geometry]\nmesh = \"../meshes/bob_small.ply\"\n[discretization]\nh = 0.05\n";
  EXPECT_FALSE(nlgeo::app::make_plan(scene_text(mesh + problem + "-1.5\n")).closest_points);
  EXPECT_TRUE(nlgeo::app::make_plan(scene_text(mesh + problem + "\"nx\"\n")).closest_points);
  EXPECT_TRUE(nlgeo::app::make_plan(scene_text(mesh + problem + "\"x*u\"\n")).closest_points);
  EXPECT_FALSE(nlgeo::app::make_plan(scene_text(mesh + problem + "\"-u^3\"\n")).closest_points);  // g(u) only
}

TEST(Planner, SteadySceneAllocatesNoTimeSeriesAndTransientDoes) {
  const std::string problem = "[problem]\n[[problem.boundary]]\ng = 0\n";
  const auto steady = nlgeo::app::make_plan(scene_text(kBall + problem));
  EXPECT_FALSE(steady.time_series);
  EXPECT_FALSE(steady.stage("time-series").run);
  EXPECT_TRUE(steady.stage("steady-solve").run);
  const auto transient = nlgeo::app::make_plan(scene_text(kBall + problem + "[time]\nmode = \"transient\"\n"));
  EXPECT_TRUE(transient.stage("time-series").run);
  EXPECT_FALSE(transient.stage("steady-solve").run);
}

TEST(Planner, CurvatureOnlyWithTheJacobianCorrection) {
  const std::string mesh = "[geometry]\nmesh = \"../meshes/bob_small.ply\"\n[discretization]\nh = 0.05\nlayer = \"kernel\"\n";
  const std::string problem = "[problem]\n[[problem.boundary]]\ng = 0\n";
  EXPECT_FALSE(nlgeo::app::make_plan(scene_text(mesh + problem)).stage("curvature").run);
  EXPECT_TRUE(nlgeo::app::make_plan(scene_text(mesh + "jacobian = true\n" + problem)).stage("curvature").run);
}

TEST(Planner, BandIsAsWideAsItsWidestReaderPlusTwoVoxels) {
  const std::string problem = "[problem]\n[[problem.boundary]]\ng = 0\n";
  // Consistent layer with the tangential correction: 2δ = 6h; without it δ = 3h plus half a cell
  // diagonal (cut-cell points outside Γ read neighbours δ further out; Problem.BandReach* pins it).
  const double half_diagonal = 0.5 * std::sqrt(3.0) * 0.05;
  EXPECT_NEAR(nlgeo::app::make_plan(scene_text(kBall + problem)).band_half_width, 8 * 0.05, 1e-12);
  EXPECT_NEAR(nlgeo::app::make_plan(scene_text(kBall + "tangential_correction = false\n" + problem)).band_half_width,
              5 * 0.05 + half_diagonal, 1e-12);
  // A kernel layer of support εσ = 2 · 0.25 beyond δ.
  EXPECT_NEAR(nlgeo::app::make_plan(scene_text(kBall + "layer = \"kernel\"\nepsilon = 0.25\nsigma = 2\n" + problem)).band_half_width,
              0.5 + 0.1, 1e-12);
  // vc-nonlocal: layer depth plus μ = δ.
  EXPECT_NEAR(nlgeo::app::make_plan(scene_text(kBall + "tangential_correction = false\n" + problem, {"problem.formulation=vc-nonlocal"}))
                  .band_half_width,
              0.3 + half_diagonal + 0.1, 1e-12);
}

TEST(SolveReport, RecordsEveryStageAsRunOrSkippedWithSeconds) {
  const TempDir dir("solve-stages");
  const fs::path scene = dir.write("ball.toml", kBall + "[problem]\nsource = 1\n[[problem.boundary]]\ntype = \"robin\"\nalpha = 1\n");
  const RunResult r = solve(dir, scene, {});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json rep = report_of(dir);
  ASSERT_EQ(rep["stages"].size(), nlgeo::app::all_stages().size());
  for (const json& s : rep["stages"]) {
    EXPECT_TRUE(s["status"] == "run" || s["status"] == "skipped") << s.dump();
    EXPECT_GE(s["seconds"].get<double>(), 0.0);
    EXPECT_FALSE(s["reason"].get<std::string>().empty());
  }
  EXPECT_EQ(stage(rep, "signed-distance")["status"], "skipped");  // analytic shape
  EXPECT_EQ(stage(rep, "time-series")["status"], "skipped");
  EXPECT_GT(stage(rep, "operator")["nonzeros"].get<long>(), 0);
  // Ball of radius 1/2, f = 1, Robin α = 1, u∞ = 0: u = (R² − r²)/6 + R/3 ≥ 1/6.
  EXPECT_NEAR(rep["flux"]["*"].get<double>(), -rep["balance"]["sources"].get<double>(), 1e-8);
}

TEST(SolveReport, GeometryOnlySceneWritesTheDistanceFieldAndNoSolution) {
  const TempDir dir("solve-sdf");
  const fs::path scene = dir.write("sdf.toml", "[geometry]\nmesh = \"" + bundled("bob_small.ply").string() +
                                                   "\"\n[discretization]\nh = 0.05\n[output]\nfields = [\"sdf\", \"phase\"]\n");
  const RunResult r = solve(dir, scene, {});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json rep = report_of(dir);
  EXPECT_EQ(stage(rep, "operator")["status"], "skipped");
  EXPECT_EQ(stage(rep, "points")["status"], "skipped");
  EXPECT_FALSE(rep.contains("solver"));
  EXPECT_FALSE(fs::exists(dir.path() / "out" / "solution.vti"));
  const json vti = read_vtk(dir.path() / "out" / "geometry.vti", "sdf");
  EXPECT_LT(vti["array"]["min"].get<double>(), 0.0);
  EXPECT_GT(vti["array"]["max"].get<double>(), 0.0);
}

TEST(SolveReport, PureNeumannBalanceIsZeroUpToTheSolvabilityConstant) {
  // Flux g = 1 into a ball with no source: incompatible data, fixed by c of eq. (22b).
  const TempDir dir("solve-neumann");
  const fs::path scene = dir.write("ball.toml", kBall + "[problem]\n[[problem.boundary]]\ng = 1\n");
  const RunResult r = solve(dir, scene, {});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json rep = report_of(dir);
  const double c = rep["neumann_c"], layer_sum = rep["layer_sum"];
  EXPECT_NEAR(c * layer_sum, rep["flux"]["*"].get<double>(), 1e-12 * layer_sum);  // c = Σζg / Σζ
  EXPECT_NEAR(c, 1.0, 1e-12);                                                     // g ≡ 1
  EXPECT_NEAR(rep["balance"]["net"].get<double>(), 0.0, 1e-12);
  EXPECT_NE(rep["balance"]["note"].get<std::string>().find("pure Neumann"), std::string::npos);
}

TEST(SolveReport, RelativeBalanceIsTakenAgainstTheGrossExchangeNotCancellingFluxes) {
  // u = x in a ball: g = nx flows in through one half and out through the other, so the net flux
  // and the sources are zero up to round-off. Their sum is no scale; the gross exchange is.
  const TempDir dir("solve-gross");
  const fs::path scene = dir.write("ball.toml", kBall + "[problem]\n[[problem.boundary]]\ng = \"nx\"\n");
  const RunResult r = solve(dir, scene, {});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json balance = report_of(dir)["balance"];
  const double gross = balance["gross"], layer_sum = report_of(dir)["layer_sum"];
  EXPECT_NEAR(gross, 0.5 * layer_sum, 0.05 * layer_sum) << "Σ V ζ |nx| is half the area";
  EXPECT_LT(std::abs(balance["relative"].get<double>()), 1e-10) << balance.dump();
}

TEST(SolveReport, ResultsDoNotDependOnTheThreadCount) {
  std::string vti[2];
  for (int threads : {1, 2}) {
    const TempDir dir("solve-threads");
    const RunResult r =
        solve(dir, scene_file("spot_cooling.toml"), {"--set", "discretization.h=0.05", "--threads", std::to_string(threads)});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    vti[threads - 1] = read_bytes(dir.path() / "out" / "solution.vti");
  }
  EXPECT_FALSE(vti[0].empty());
  EXPECT_TRUE(vti[0] == vti[1]) << "solution.vti differs between 1 and 2 threads";
}

// ---- progress ------------------------------------------------------------------------------

TEST(Progress, QuietPrintsNothingLiveRedrawsOneLinePlainPrintsLines) {
  using nlgeo::app::Progress;
  using nlgeo::app::ProgressMode;
  std::ostringstream quiet_out, live_out, plain_out;
  Progress quiet(ProgressMode::quiet, quiet_out), live(ProgressMode::live, live_out), plain(ProgressMode::plain, plain_out);
  for (Progress* p : {&quiet, &live, &plain}) {
    p->begin("time stepping");
    for (int i = 1; i <= 5; ++i) {
      p->update(i / 5.0, "step " + std::to_string(i) + " of 5");
      std::this_thread::sleep_for(std::chrono::milliseconds(120));
    }
    p->end("5 steps");
  }
  EXPECT_TRUE(quiet_out.str().empty());
  // live: the bar is redrawn in place (carriage return + erase line), then the summary line.
  EXPECT_NE(live_out.str().find("\r\033[K  time stepping [####"), std::string::npos) << live_out.str();
  EXPECT_NE(live_out.str().find("  time stepping: 5 steps, "), std::string::npos);
  // plain (logs): no carriage returns, no bar for a stage shorter than 2 s, one line per event.
  EXPECT_EQ(plain_out.str().find('\r'), std::string::npos);
  EXPECT_EQ(lines_of(plain_out.str()).size(), 2U) << plain_out.str();
}

// ---- bad input -----------------------------------------------------------------------------

TEST(SolveBadInput, SceneErrorsNameFileLineAndKeyAndWriteNothing) {
  const TempDir dir("solve-bad");
  struct Case {
    std::string text;
    std::vector<std::string> keywords;
  };
  const std::vector<Case> cases{
      {kBall + "detla = 0.1\n", {"scene.toml:6", "discretization.detla", "unknown key", "delta"}},
      {kBall + "delta = true\n", {"scene.toml:6", "discretization.delta"}},
      {"[geometry]\nshape = \"ball\"\nradius = 0.5\n[discretization]\ndelta = \"3h\"\n", {"discretization.h", "missing"}},
      {kBall + "[problem]\nsource = \"sin(x\"\n[[problem.boundary]]\ng = 0\n", {"scene.toml:7", "problem.source", "parse"}},
      {kBall + "delta = \"3k\"\n", {"scene.toml:6", "discretization.delta", "3h"}},
      {kBall + "[problem]\n[[problem.boundary]]\nregion = \"lid\"\ng = 0\n", {"problem.boundary[0].region", "lid", "surface"}},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const fs::path scene = dir.write("scene.toml", cases[i].text);
    SCOPED_TRACE("case " + std::to_string(i) + ":\n" + cases[i].text);
    expect_refusal(dir, solve(dir, scene, {}), cases[i].keywords);
  }
  const fs::path scene = dir.write("scene.toml", kBall);
  expect_refusal(dir, solve(dir, scene, {"--set", "discretization.hh=1"}), {"--set", "discretization.hh", "unknown key"});
  // The facets' normals on a surface that curves them: contradictory, refused with the way out.
  expect_refusal(
      dir,
      solve(dir, scene_file("manufactured_torus.toml"), {"--set", "geometry.surface=\"smooth\"", "--set", "geometry.normals=\"face\""}),
      {"geometry.normals", "surface = \"flat\""});
  // An error found after the output directory was made (the region names need the geometry)
  // removes the directory it created.
  const fs::path lid = dir.write("lid.toml", kBall + "[problem]\n[[problem.boundary]]\nregion = \"lid\"\ng = 0\n");
  const fs::path fresh = dir.path() / "fresh" / "out";
  const RunResult r = run_nlgeo(dir.path(), {"solve", lid.string(), "--out", fresh.string(), "--quiet"});
  EXPECT_EQ(r.exit_code, kParameter) << r.err;
  EXPECT_FALSE(fs::exists(fresh)) << "left an empty output directory";
}

TEST(SolveBadInput, UnwritableOutputDirectoryIsRefusedBeforeAnyWork) {
  const TempDir dir("solve-unwritable");
  const fs::path blocker = dir.write("file", "not a directory");
  const fs::path scene = dir.write("ball.toml", kBall + "[problem]\n[[problem.boundary]]\ntype = \"robin\"\nalpha = 1\n");
  const RunResult r = run_nlgeo(dir.path(), {"solve", scene.string(), "--out", (blocker / "out").string(), "--quiet"});
  EXPECT_EQ(r.exit_code, kOutput) << r.err;
  EXPECT_NE(r.err.find("is an existing file, not a directory"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--out"), std::string::npos) << r.err;
}

TEST(SolveBadInput, GridTooFineForThisMachineIsRefusedBeforeItAllocates) {
  // A scene in metres on a mesh in millimetres asks for 10⁹ times the points: refused at once
  // with both sizes, not killed by the out-of-memory killer minutes later.
  const TempDir dir("solve-too-fine");
  const fs::path scene = dir.write("plate.toml", "[geometry]\nmesh = \"" + bundled("plate_holes.STL").string() +
                                                     "\"\n[discretization]\nh = 0.05\n[problem]\nsource = 1\n"
                                                     "[[problem.boundary]]\ntype = \"robin\"\nalpha = 1\n");
  const auto t0 = std::chrono::steady_clock::now();
  const RunResult r = solve(dir, scene, {});
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.err.find("GB of memory are available; use a larger discretization.h (and check the mesh's units)"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("points at h = 0.05"), std::string::npos) << r.err;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 30.0);
  EXPECT_FALSE(fs::exists(dir.path() / "out" / "report.json"));
}

/// Solves a Robin cooling problem (f = 1, α = 1) at h = 0.02 on `boxes` and returns its report.
json solve_boxes(const TempDir& dir, const std::vector<std::array<double, 6>>& boxes, const std::string& discretization = {}) {
  const fs::path mesh = dir.write("boxes.obj", boxes_obj(boxes));
  const fs::path scene =
      dir.write("boxes.toml", "[geometry]\nmesh = \"" + mesh.string() + "\"\n[discretization]\nh = 0.02\n" + discretization +
                                  "[problem]\nsource = 1\n[[problem.boundary]]\ntype = \"robin\"\nalpha = 1\n");
  const RunResult r = solve(dir, scene, {});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return report_of(dir);
}

/// The report's warning that contains `needle` (empty when none does).
std::string warning_with(const json& rep, const std::string& needle) {
  for (const json& w : rep["warnings"])
    if (w.get<std::string>().find(needle) != std::string::npos) return w;
  return {};
}

TEST(SolveBadInput, WallThinnerThanTheHorizonIsWarnedWithTheNumbers) {
  // A unit cube and a separate fin 0.1 thick: at h = 0.02, δ = 0.06 reaches across the fin.
  const TempDir dir("solve-thin");
  const json rep = solve_boxes(dir, {{0, 0, 0, 1, 1, 1}, {1.2, 0.2, 0.45, 2.0, 0.8, 0.55}});
  const std::string warning = warning_with(rep, "thinner");
  ASSERT_FALSE(warning.empty()) << rep["warnings"].dump();
  EXPECT_NE(warning.find("0.12"), std::string::npos) << warning;  // 2 max(δ, ε)
  EXPECT_NE(warning.find("0.1 thick"), std::string::npos) << warning;
  EXPECT_NEAR(stage(rep, "feature-size")["half_thickness"].get<double>(), 0.05, 0.011);
  EXPECT_EQ(warning_with(rep, "gap"), "") << "the fin is 0.2 from the cube, beyond delta: no gap warning";
}

TEST(SolveBadInput, WallBeyondThisMachinesReachIsWarnedWithTheEstimateAndWhatWorks) {
  // A fin 0.003 thick: resolving it needs h below 0.0005, about 10^10 points of a unit cube.
  const TempDir dir("solve-thin-out-of-reach");
  const json rep = solve_boxes(dir, {{0, 0, 0, 1, 1, 1}, {1.2, 0.2, 0.4985, 2.0, 0.8, 0.5015}});
  const std::string warning = warning_with(rep, "thinner");
  ASSERT_FALSE(warning.empty()) << rep["warnings"].dump();
  EXPECT_NE(warning.find("GB, beyond the"), std::string::npos) << warning;
  EXPECT_NE(warning.find("GB of this machine"), std::string::npos) << warning;
  EXPECT_NE(warning.find("What works:"), std::string::npos) << warning;
  EXPECT_NE(warning.find("repair"), std::string::npos) << warning;
  EXPECT_NE(warning.find("layer_sum_relative_error"), std::string::npos) << warning;
  EXPECT_EQ(warning.find("to resolve it"), std::string::npos) << "no advice that cannot be followed: " << warning;
}

TEST(SolveBadInput, GapNarrowerThanTheHorizonIsWarnedWithTheNumbersWithoutLineOfSight) {
  // Two blocks 0.04 apart: at h = 0.02, δ = 0.06 reaches across the slot between them. With line
  // of sight the pairs across it are cut (e2e_dirty_meshes); without, heat crosses it, and the
  // run says where.
  const TempDir dir("solve-gap");
  const json rep = solve_boxes(dir, {{0, 0, 0, 0.6, 0.6, 0.3}, {0, 0, 0.34, 0.6, 0.6, 0.64}}, "line_of_sight = false\n");
  const std::string warning = warning_with(rep, "gaps narrower than the horizon 0.06");
  ASSERT_FALSE(warning.empty()) << rep["warnings"].dump();
  EXPECT_NE(warning.find("about 0.04 wide"), std::string::npos) << warning;
  EXPECT_NE(warning.find("delta below 0.04"), std::string::npos) << warning;
  EXPECT_NEAR(stage(rep, "feature-size")["gap_width"].get<double>(), 0.04, 0.021);
}

TEST(SolveBadInput, LayerThatMissesTheSurfaceAreaIsWarnedWithTheNumbers) {
  // The paper's kernel layer of width ε = 3h on a tube of radius 0.25 without the Jacobian: its
  // mean depth ε/2 shrinks the area it carries by ~ε/(2r).
  const TempDir dir("solve-layer");
  const fs::path scene = dir.write("torus.toml",
                                   "[geometry]\nshape = \"torus\"\nmajor_radius = 1\nminor_radius = 0.25\n"
                                   "[discretization]\nh = 0.04\nlayer = \"kernel\"\nlayer_kernel = \"smooth\"\n"
                                   "[problem]\nsource = 1\n[[problem.boundary]]\ntype = \"robin\"\nalpha = 1\n");
  const RunResult r = solve(dir, scene, {});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json rep = report_of(dir);
  ASSERT_EQ(rep["warnings"].size(), 1U) << rep["warnings"].dump();
  const std::string w = rep["warnings"][0];
  EXPECT_NE(w.find("boundary layer sums to"), std::string::npos) << w;
  EXPECT_NE(w.find("jacobian = true"), std::string::npos) << w;
  const double rel = stage(rep, "boundary-layer")["layer_sum_relative_error"];
  EXPECT_LT(rel, -0.05);
  // The default layer carries the area to within a few percent: no warning.
  const TempDir quiet("solve-layer-default");
  const fs::path plain = quiet.write("torus.toml",
                                     "[geometry]\nshape = \"torus\"\nmajor_radius = 1\nminor_radius = 0.25\n"
                                     "[discretization]\nh = 0.04\n[problem]\nsource = 1\n[[problem.boundary]]\n"
                                     "type = \"robin\"\nalpha = 1\n");
  ASSERT_EQ(solve(quiet, plain, {}).exit_code, 0);
  EXPECT_TRUE(report_of(quiet)["warnings"].empty()) << report_of(quiet)["warnings"].dump();
}

/// A run of Example 3 that steps until it is stopped (no steady stop, t_end far away), its
/// stderr going to `err`; returns once it is stepping and has staged a few frames.
pid_t start_endless_run(const fs::path& out, const fs::path& err) {
  const std::string command =
      "exec " + nlgeo_test::shell_quote(NLGEO_BINARY) + " solve " + nlgeo_test::shell_quote(scene_file("paper_example3.toml").string()) +
      " --out " + nlgeo_test::shell_quote(out.string()) +
      " --set time.t_end=1e9 --set time.steady_tolerance=0 --set time.output_every=0 2>" + nlgeo_test::shell_quote(err.string());
  // exec, so that the signal reaches nlgeo itself, not only the shell
  const char* argv[] = {"/bin/sh", "-c", command.c_str(), nullptr};
  pid_t pid = 0;
  if (posix_spawn(&pid, "/bin/sh", nullptr, nullptr, const_cast<char* const*>(argv), environ) != 0) return -1;
  const auto start = std::chrono::steady_clock::now();
  while (read_bytes(err).find("time stepping") == std::string::npos && std::chrono::steady_clock::now() - start < std::chrono::seconds(60))
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the first frame is staged by now
  return pid;
}

TEST(SolveBadInput, InterruptedRunExitsNonZeroAndLeavesNothing) {
  // SIGTERM (a batch system's stop, `kill`) is handled like Ctrl-C; the exit code says which.
  for (const auto& [signal, code, words] :
       {std::tuple{SIGINT, 130, "interrupted by Ctrl-C"}, std::tuple{SIGTERM, 143, "interrupted by SIGTERM"}}) {
    SCOPED_TRACE(words);
    const TempDir dir("solve-interrupt");
    const fs::path out = dir.path() / "out", err = dir.path() / "stderr.txt";
    const pid_t pid = start_endless_run(out, err);
    ASSERT_GT(pid, 0);
    ASSERT_EQ(::kill(pid, signal), 0);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status)) << "killed instead of exiting cleanly";
    EXPECT_EQ(WEXITSTATUS(status), code);
    const std::string text = read_bytes(err);
    EXPECT_NE(text.find(std::string("nlgeo: error: ") + words), std::string::npos) << text;
    EXPECT_NE(text.find("no results were written"), std::string::npos) << text;
    EXPECT_FALSE(fs::exists(out)) << "left behind: " << joined(listing(out));
  }
}

TEST(SolveBadInput, AKilledRunsStagingIsRemovedByTheNextRun) {
  // SIGKILL (the OOM killer, mpirun ending its ranks) leaves no chance to clean up; the next run
  // into the directory, holding its lock, removes the dead run's staging directory.
  const TempDir dir("solve-killed");
  const fs::path out = dir.path() / "out", err = dir.path() / "stderr.txt";
  const pid_t first = start_endless_run(out, err);
  ASSERT_GT(first, 0);
  ASSERT_EQ(::kill(first, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(first, &status, 0), first);
  const fs::path dead = out / (".nlgeo-partial-" + std::to_string(first));
  ASSERT_TRUE(fs::exists(dead)) << joined(listing(out));
  const RunResult next = run_nlgeo(dir.path(), {"solve", scene_file("paper_example3.toml").string(), "--out", out.string(), "--quiet"});
  ASSERT_EQ(next.exit_code, 0) << next.err;
  EXPECT_FALSE(fs::exists(dead)) << joined(listing(out));
  EXPECT_TRUE(fs::exists(out / "report.json"));
}

TEST(SolveBadInput, SecondRunIntoTheSameDirectoryRefusesAndLeavesTheFirstWhole) {
  const TempDir dir("solve-collide");
  const fs::path out = dir.path() / "out", err = dir.path() / "stderr.txt";
  const pid_t first = start_endless_run(out, err);
  ASSERT_GT(first, 0);
  const std::vector<std::string> staged = listing(out);
  const RunResult second = run_nlgeo(dir.path(), {"solve", scene_file("paper_example3.toml").string(), "--out", out.string(), "--quiet"});
  EXPECT_EQ(second.exit_code, 4) << second.err;
  EXPECT_NE(second.err.find("another nlgeo run (process " + std::to_string(first) + ") is writing into"), std::string::npos) << second.err;
  EXPECT_EQ(lines_of(second.err).size(), 1U) << second.err;
  EXPECT_EQ(listing(out), staged) << "the second run touched the first one's directory";
  ASSERT_EQ(::kill(first, SIGTERM), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(first, &status, 0), first);
  // The lock goes with the run: a third run into the same directory succeeds and is whole.
  const RunResult third = run_nlgeo(dir.path(), {"solve", scene_file("paper_example3.toml").string(), "--out", out.string(), "--quiet"});
  ASSERT_EQ(third.exit_code, 0) << third.err;
  EXPECT_TRUE(fs::exists(out / "report.json"));
  EXPECT_FALSE(fs::exists(out / ".nlgeo-lock"));
}

TEST(SolveBadInput, OutputDirectoryThatIsAFileOrHoldsTheInputIsRefused) {
  const TempDir dir("solve-outdir");
  const fs::path file = dir.write("taken", "a file");
  const fs::path scene = dir.write("ball.toml", kBall + "[problem]\n[[problem.boundary]]\ntype = \"robin\"\nalpha = 1\n");
  const RunResult r = run_nlgeo(dir.path(), {"solve", scene.string(), "--out", file.string(), "--quiet"});
  EXPECT_EQ(r.exit_code, 4) << r.err;
  EXPECT_NE(r.err.find("is an existing file, not a directory"), std::string::npos) << r.err;
  const auto before = listing(dir.path());
  const RunResult own = run_nlgeo(dir.path(), {"solve", scene.string(), "--out", dir.path().string(), "--quiet"});
  EXPECT_EQ(own.exit_code, 4) << own.err;
  EXPECT_NE(own.err.find("is the directory of the run's input 'ball.toml'"), std::string::npos) << own.err;
  EXPECT_EQ(listing(dir.path()), before);
}

}  // namespace
