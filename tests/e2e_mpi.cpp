// MPI runs (`mpirun -n P nlgeo solve SCENE`, nonlocal/distributed.hpp): the same manufactured
// scenes on 1, 2 and 3 ranks (--oversubscribe on a 2-core machine) give the same answer: errors
// equal to the single-process run's within the solver tolerance, fluxes within it, iteration counts
// within 10% of one rank's; PETSc options pass through; a bad scene fails on every rank, once, with
// a non-zero exit and no hang.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "tests/test_support.hpp"

namespace {

namespace fs = std::filesystem;
using nlgeo_test::read_bytes;
using nlgeo_test::read_vtk;
using nlgeo_test::run_nlgeo;
using nlgeo_test::RunResult;
using nlgeo_test::TempDir;
using nlgeo_test::write_bytes;
using nlohmann::json;

/// The manufactured ball of the accuracy benchmark (u = sin 2x + z cos 3y + xy) at h = 1/32.
std::string ball_scene(const std::string& boundary, const std::string& extra = "") {
  return R"toml([geometry]
shape = "ball"
radius = 0.5

[discretization]
h = 0.03125
delta = "3h"

[problem]
formulation = "vc-local"
source = "4*sin(2*x) + 9*z*cos(3*y)"
exact = "sin(2*x) + z*cos(3*y) + x*y"

)toml" + boundary +
         extra +
         R"toml(
[output]
fields = ["solution"]
)toml";
}

const std::string kRobin = R"toml([[problem.boundary]]
type = "robin"
alpha = 1
u_inf = "sin(2*x) + z*cos(3*y) + x*y + (2*cos(2*x) + y)*nx + (-3*z*sin(3*y) + x)*ny + cos(3*y)*nz"
)toml";
// Pure Neumann: the exact flux, the solution's mean fixed to the exact one's (0 by symmetry up to
// the xy term, which averages to 0 on the ball).
const std::string kNeumann = R"toml([[problem.boundary]]
type = "flux"
g = "(2*cos(2*x) + y)*nx + (-3*z*sin(3*y) + x)*ny + cos(3*y)*nz"
)toml";
const std::string kImplicit = R"toml(
[time]
mode = "transient"
scheme = "implicit"
dt = 0.01
t_end = 0.05
)toml";

/// Runs the scene on `ranks` ranks (0: without mpirun) and returns its report.
json solve_on(const TempDir& dir, const std::string& scene, int ranks, const std::vector<std::string>& petsc = {},
              RunResult* result = nullptr) {
  const fs::path file = dir.path() / "scene.toml", out = dir.path() / ("out" + std::to_string(ranks));
  write_bytes(file, scene);
  std::vector<std::string> args{"solve", file.string(), "--out", out.string(), "--quiet"};
  if (!petsc.empty()) {
    args.push_back("--");
    args.insert(args.end(), petsc.begin(), petsc.end());
  }
  std::vector<std::string> launcher;
  // No leak report from Open MPI's never-freed MPI_Init allocations under the sanitizers.
  if (ranks > 0)
    launcher = {"env",
                "ASAN_OPTIONS=detect_leaks=0",
                "OMPI_ALLOW_RUN_AS_ROOT=1",
                "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1",
                "timeout",
                "300",
                NLGEO_MPIRUN,
                "--oversubscribe",
                "-n",
                std::to_string(ranks)};
  const RunResult r = run_nlgeo(dir.path(), args, launcher);
  if (result != nullptr) *result = r;
  if (r.exit_code != 0) return json();
  return json::parse(read_bytes(out / "report.json"));
}

/// The iterations of a report's solver (steady or transient).
int iterations_of(const json& report) {
  const json& s = report["solver"];
  return s.contains("linear_iterations") ? s["linear_iterations"].get<int>() : s["total_iterations"].get<int>();
}

double total_flux(const json& report) {
  double total = 0.0;
  for (const auto& [name, value] : report["flux"].items()) total += value.get<double>();
  return total;
}

/// P = 1, 2, 3 against the single-process run and against each other.
void expect_same_answer(const std::string& scene, double flux_scale) {
  TempDir dir("mpi");
  RunResult serial_run;
  const json serial = solve_on(dir, scene, 0, {}, &serial_run);
  ASSERT_EQ(serial_run.exit_code, 0) << serial_run.err;
  const double l2 = serial["errors"]["l2_relative"].get<double>();
  json one;
  for (int ranks = 1; ranks <= 3; ++ranks) {
    RunResult run;
    const json report = solve_on(dir, scene, ranks, {}, &run);
    ASSERT_EQ(run.exit_code, 0) << ranks << " ranks: " << run.err;
    EXPECT_EQ(report["solver"]["ranks"].get<int>(), ranks);
    if (ranks == 1) one = report;
    // Both solves stop at ‖r‖ ≤ 1e-10 ‖b‖: the errors agree to far better than 1e-6 of themselves.
    EXPECT_NEAR(report["errors"]["l2_relative"].get<double>(), l2, 1e-6 * l2) << ranks << " ranks";
    EXPECT_NEAR(total_flux(report), total_flux(serial), 1e-8 * flux_scale) << ranks << " ranks";
    const int it = iterations_of(report), it1 = iterations_of(one);
    EXPECT_LE(std::abs(it - it1), std::max(1, it1 / 10)) << ranks << " ranks: " << it << " iterations, " << it1 << " on one rank";
    EXPECT_EQ(report["points"], serial["points"]);
    // P > 1 ranks build distributed: no rank holds the whole system.
    const bool distributed = ranks > 1;
    EXPECT_EQ(report["solver"]["build"], distributed ? "distributed" : "replicated") << ranks << " ranks";
    if (distributed) {
      json points;
      for (const json& stage : report["stages"])
        if (stage["stage"] == "points") points = stage;
      ASSERT_TRUE(points.contains("largest_rank_window")) << report["stages"].dump();
      EXPECT_LT(points["largest_rank_window"].get<double>(), serial["points"].get<double>()) << ranks << " ranks";
      EXPECT_NEAR(report["layer_sum"].get<double>(), serial["layer_sum"].get<double>(), 1e-12 * serial["layer_sum"].get<double>());
    }
  }
}

TEST(Mpi, RobinBallGivesTheSameAnswerOnOneTwoAndThreeRanks) { expect_same_answer(ball_scene(kRobin), 1.0); }

TEST(Mpi, PureNeumannBallGivesTheSameAnswerOnOneTwoAndThreeRanks) { expect_same_answer(ball_scene(kNeumann), 1.0); }

TEST(Mpi, BoxWithAFixedValueFaceGivesTheSameAnswerOnOneTwoAndThreeRanks) {
  // Faces, edges and corners (face terms), a value collar of fixed points across the slabs, and
  // the flux per region: the collar's flux is an operator product over the slabs' halos.
  const std::string scene = R"toml([geometry]
shape = "box"
min = [-0.5, -0.4, -0.45]
max = [0.5, 0.4, 0.45]

[[geometry.region]]
name = "hot"
where = "x > 0.49"

[discretization]
h = 0.04
delta = "3h"

[problem]
formulation = "vc-local"
source = "4*sin(2*x) + 9*z*cos(3*y)"
exact = "sin(2*x) + z*cos(3*y) + x*y"

[[problem.boundary]]
region = "surface"
type = "robin"
alpha = 1
u_inf = "sin(2*x) + z*cos(3*y) + x*y + (2*cos(2*x) + y)*nx + (-3*z*sin(3*y) + x)*ny + cos(3*y)*nz"

[[problem.boundary]]
region = "hot"
type = "value"
value = "sin(2*x) + z*cos(3*y) + x*y"

[output]
fields = ["solution"]
)toml";
  expect_same_answer(scene, 1.0);
  TempDir dir("mpi-box");
  const json serial = solve_on(dir, scene, 0), three = solve_on(dir, scene, 3);
  ASSERT_TRUE(three.contains("flux"));
  for (const std::string region : {"surface", "hot"})
    EXPECT_NEAR(three["flux"][region].get<double>(), serial["flux"][region].get<double>(), 1e-8) << region;
}

TEST(Mpi, MeshSceneCutsItsDistanceBandIntoSlabs) {
  // Spot (a closed mesh, 1.7 tall) cooled by Robin: each of 2 ranks keeps the band nodes of its
  // slab and reach only, and the thin-feature check, reduced over the ranks, is the serial one.
  const std::string scene = "[geometry]\nmesh = \"" + std::string(NLGEO_SOURCE_DIR) + "/data/meshes/spot.obj\"\n" + R"toml(
[discretization]
h = 0.045
delta = "3h"

[problem]
formulation = "vc-local"
source = 10

[[problem.boundary]]
type = "robin"
alpha = 2
u_inf = 0

[output]
fields = ["solution", "sdf"]
)toml";
  TempDir dir("mpi-mesh");
  RunResult run;
  const json serial = solve_on(dir, scene, 0, {}, &run);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json two = solve_on(dir, scene, 2, {}, &run);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(two["solver"]["build"], "distributed");
  EXPECT_EQ(two["points"], serial["points"]);
  const double flux = total_flux(serial);
  EXPECT_NEAR(total_flux(two), flux, 1e-8 * std::abs(flux));
  auto stage = [](const json& report, const std::string& name) {
    for (const json& s : report["stages"])
      if (s["stage"] == name) return s;
    return json();
  };
  // Rank 0's band: its slab (half the part) and the band's reach beyond it: 0.82
  // of the whole band at this coarse h (0.66 at the scene's h = 0.015).
  EXPECT_LT(stage(two, "signed-distance")["band_nodes"].get<double>(), 0.9 * stage(serial, "signed-distance")["band_nodes"].get<double>());
  for (const char* key : {"ridge_nodes_below_width", "inside_band_nodes", "gap_ridge_nodes_below_horizon"})
    EXPECT_EQ(stage(two, "feature-size")[key], stage(serial, "feature-size")[key]) << key;
  EXPECT_EQ(two["warnings"].size(), serial["warnings"].size());
}

TEST(Mpi, ImplicitEulerStepsGiveTheSameAnswerOnOneTwoAndThreeRanks) { expect_same_answer(ball_scene(kRobin, kImplicit), 1.0); }

TEST(Mpi, ExplicitEulerTakesTheSameStepAndGivesTheSameAnswerOnOneTwoAndThreeRanks) {
  // The automatic step is 0.9 × 2 / λ_max from 40 Lanczos steps: every rank draws the whole
  // system's start vector and exchanges the halo each step, so P does not change the step.
  const std::string explicit_steps = R"toml(
[time]
mode = "transient"
scheme = "explicit"
t_end = 0.002
)toml";
  const std::string scene = ball_scene(kRobin, explicit_steps);
  expect_same_answer(scene, 1.0);
  TempDir dir("mpi-explicit");
  const json serial = solve_on(dir, scene, 0), three = solve_on(dir, scene, 3);
  ASSERT_TRUE(three.contains("solver"));
  EXPECT_NEAR(three["solver"]["dt_limit"].get<double>(), serial["solver"]["dt_limit"].get<double>(),
              1e-9 * serial["solver"]["dt_limit"].get<double>());
  EXPECT_EQ(three["solver"]["steps"], serial["solver"]["steps"]);
}

TEST(Mpi, FieldsAreOneParallelDatasetWithOnePiecePerRank) {
  // ParaView opens solution.pvti (and a transient run's .pvd of .pvti frames) as one dataset:
  // the serial file's grid, its NaN outside Ω, and the same values within the solver tolerance.
  TempDir dir("mpi-pieces");
  RunResult run;
  solve_on(dir, ball_scene(kRobin), 0, {}, &run);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json report = solve_on(dir, ball_scene(kRobin), 3, {}, &run);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(report["outputs"]["format"], "pvti");
  EXPECT_EQ(report["outputs"]["pieces"], 3);
  for (int r = 0; r < 3; ++r) EXPECT_TRUE(fs::exists(dir.path() / "out3" / ("solution_p" + std::to_string(r) + ".vti")));
  const json serial = read_vtk(dir.path() / "out0" / "solution.vti", "solution");
  const json pieces = read_vtk(dir.path() / "out3" / "solution.pvti", "solution");
  EXPECT_EQ(pieces["dims"], serial["dims"]);
  EXPECT_EQ(pieces["origin"], serial["origin"]);
  EXPECT_EQ(pieces["array"]["nan_count"], serial["array"]["nan_count"]);
  EXPECT_NEAR(pieces["array"]["max"].get<double>(), serial["array"]["max"].get<double>(), 1e-7);
  EXPECT_NEAR(pieces["array"]["min"].get<double>(), serial["array"]["min"].get<double>(), 1e-7);

  const json transient = solve_on(dir, ball_scene(kRobin, kImplicit), 2, {}, &run);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json series = read_vtk(dir.path() / "out2" / "solution.pvd", "solution");
  ASSERT_EQ(series["type"], "Collection");
  EXPECT_GE(series["datasets"].size(), 2u);
  for (const json& frame : series["datasets"]) EXPECT_EQ(frame["dims"], serial["dims"]);
}

TEST(Mpi, PetscOptionsPassThrough) {
  TempDir dir("mpi-options");
  RunResult run;
  const json report = solve_on(dir, ball_scene(kRobin), 2, {"-ksp_monitor", "-pc_type", "jacobi"}, &run);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("KSP Residual norm"), std::string::npos) << run.out;
  EXPECT_EQ(report["solver"]["method"], "ksp-cg + jacobi");
  EXPECT_GT(iterations_of(report), 40);  // Jacobi: iterations ∝ 1/h, against BoomerAMG's ~28
}

TEST(Mpi, BadSceneFailsOnEveryRankWithoutHanging) {
  TempDir dir("mpi-bad");
  RunResult run;
  std::string scene = ball_scene(kRobin);
  scene.replace(scene.find("h = 0.03125"), 11, "h = -1");
  solve_on(dir, scene, 2, {}, &run);
  EXPECT_NE(run.exit_code, 0);
  EXPECT_NE(run.err.find("nlgeo: error:"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("discretization.h"), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find("(rank 1 of 2)"), std::string::npos) << "said once, by rank 0: " << run.err;
  EXPECT_FALSE(fs::exists(dir.path() / "out2" / "report.json"));
}

TEST(Mpi, MoreRanksThanPlanesWithPointsAreRefusedBeforeTheRanksMeet) {
  // A plate three planes thick on five ranks: every rank refuses the cut alike, before any
  // collective call, and exits 3 with the fix; nothing is written.
  TempDir dir("mpi-thin");
  RunResult run;
  const std::string scene = R"toml([geometry]
shape = "box"
min = [-0.5, -0.5, -0.05]
max = [0.5, 0.5, 0.05]

[discretization]
h = 0.03
delta = "1.5h"

[problem]
source = 1

[[problem.boundary]]
type = "robin"
alpha = 1
u_inf = 0
)toml";
  solve_on(dir, scene, 5, {}, &run);
  EXPECT_EQ(run.exit_code, 3) << run.err;
  const std::string said = "only 3 planes hold points; run on at most 3 ranks";
  ASSERT_NE(run.err.find(said), std::string::npos) << run.err;
  EXPECT_EQ(run.err.find(said, run.err.find(said) + 1), std::string::npos) << "said once, by rank 0: " << run.err;
  EXPECT_EQ(run.err.find("MPI_ABORT"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir.path() / "out5"));
}

TEST(Mpi, PetscOptionsWithoutMpirunAreRefused) {
  TempDir dir("mpi-no-launcher");
  RunResult run;
  solve_on(dir, ball_scene(kRobin), 0, {"-ksp_monitor"}, &run);
  EXPECT_EQ(run.exit_code, 3);
  EXPECT_NE(run.err.find("apply to MPI runs only"), std::string::npos) << run.err;
}

}  // namespace
