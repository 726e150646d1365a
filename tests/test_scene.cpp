// Scene files: a full scene lands in the structs with lengths resolved and defaults filled; every
// kind of mistake is a SceneError that names the file, the line, the key and the fix; `--set`
// overrides edit the tree before validation and are reported as "--set".
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "apps/common/scene.hpp"
#include "test_support.hpp"

namespace nlgeo::app {
namespace {

const std::filesystem::path kMeshes = std::filesystem::path(NLGEO_SOURCE_DIR) / "data" / "meshes";

/// A geometry-only scene with a ball, to which tests append tables.
const std::string kBall = R"([geometry]
shape = "ball"
center = [0, 0, 0]
radius = 0.5

[discretization]
h = 0.02
)";

/// A ball with a pure-flux problem.
const std::string kProblem = kBall + R"(
[problem]
formulation = "vc-local"
source = "1"

[[problem.boundary]]
region = "*"
type = "flux"
g = "-1"
)";

Scene parse(const std::string& text, const std::vector<std::string>& overrides = {}) {
  return parse_scene(text, "scene.toml", kMeshes, overrides);
}

/// The SceneError message of parsing `text` (fails the test when it parses).
std::string error_of(const std::string& text, const std::vector<std::string>& overrides = {}) {
  try {
    (void)parse(text, overrides);
  } catch (const SceneError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a SceneError for:\n" << text;
  return {};
}

/// The scene file itself cannot be used (not TOML, or a file it names is missing): InputError.
std::string input_error_of(const std::string& text) {
  try {
    (void)parse(text, {});
  } catch (const SceneError& e) {
    ADD_FAILURE() << "a value error, expected an input error: " << e.what();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected an InputError for:\n" << text;
  return {};
}

bool has(const std::string& message, const std::string& part) { return message.find(part) != std::string::npos; }

#define EXPECT_HAS(message, part) EXPECT_TRUE(has(message, part)) << "message: " << (message) << "\nexpected: " << (part)

TEST(Scene, FullSceneLandsInTheStructsWithLengthsResolvedAndDefaultsFilled) {
  const std::string text = R"(# a ball with two regions
[geometry]
shape = "ball"
center = [0.1, 0, -0.2]
radius = 1   # an integer where a float is expected

[[geometry.region]]
name = "hot"
where = "z > 0"

[[geometry.region]]
name = "side"
where = "abs(nx) > 0.9"

[discretization]
h = 0.02
delta = "3h"
epsilon = "2.5 h"
kernel = "gaussian"
mu = 0.05
cut_cells = false
face_split = false

[problem]
formulation = "vc-nonlocal"
kappa = "1 + x*x"
source = 0
exact = "x*y"
max_iterations = 500

[[problem.boundary]]
region = "hot"
type = "robin"
alpha = 2
u_inf = "x"

[[problem.boundary]]
type = "flux"
g = "-u*u"
dg_du = "-2*u"

[[problem.boundary]]
region = "side"
type = "value"
value = -1.5

[time]
mode = "transient"
t_end = 0.5
dt = "auto"
scheme = "implicit"
output_every = 10

[output]
dir = "runs/ball"
fields = ["solution", "error", "sdf"]
)";
  const Scene s = parse(text);
  EXPECT_EQ(s.file, "scene.toml");
  EXPECT_EQ(s.geometry.shape, "ball");
  EXPECT_TRUE(s.geometry.mesh.empty());
  EXPECT_EQ(s.geometry.center, (Vec3{0.1, 0.0, -0.2}));
  EXPECT_EQ(s.geometry.radius, 1.0);
  ASSERT_EQ(s.geometry.regions.size(), 2u);
  EXPECT_EQ(s.geometry.regions[0].name, "hot");
  EXPECT_EQ(s.geometry.regions[0].where.text, "z > 0");
  EXPECT_EQ(s.geometry.regions[0].where.key, "geometry.region[0].where");
  EXPECT_EQ(s.geometry.regions[0].where.where, "scene.toml:9");
  EXPECT_EQ(s.geometry.regions[1].name, "side");

  const ProblemSpec& d = s.spec;
  EXPECT_EQ(d.spacing, 0.02);
  EXPECT_DOUBLE_EQ(d.horizon, 0.06);
  EXPECT_DOUBLE_EQ(d.epsilon, 0.05);
  EXPECT_EQ(d.mu, 0.05);
  EXPECT_EQ(d.kernel, "gaussian");
  EXPECT_FALSE(d.cut_cells);
  EXPECT_FALSE(d.face_split);
  EXPECT_TRUE(d.moment_correction);  // defaults
  EXPECT_EQ(d.layer, LayerChoice::consistent);
  EXPECT_EQ(d.sigma, 1.0);

  ASSERT_TRUE(s.has_problem);
  const SceneProblem& p = s.problem;
  EXPECT_EQ(s.spec.formulation, Formulation::vc_nonlocal);
  EXPECT_EQ(p.kappa.text, "1 + x*x");
  EXPECT_EQ(p.source.text, "0");  // a TOML number becomes expression text
  EXPECT_EQ(p.exact.text, "x*y");
  EXPECT_EQ(s.solver.max_iterations, 500);
  EXPECT_EQ(s.solver.tolerance, 1e-10);
  EXPECT_EQ(s.solver.nullspace, NullspaceChoice::mean);
  ASSERT_EQ(p.boundary.size(), 3u);
  EXPECT_EQ(p.boundary[0].region, "hot");
  EXPECT_EQ(p.boundary[0].type, BoundaryKind::robin);
  EXPECT_EQ(p.boundary[0].alpha, 2.0);
  EXPECT_EQ(p.boundary[0].u_inf.text, "x");
  EXPECT_EQ(p.boundary[0].where, "scene.toml:31");
  EXPECT_EQ(p.boundary[1].region, "*");
  EXPECT_EQ(p.boundary[1].g.text, "-u*u");
  EXPECT_EQ(p.boundary[1].dg_du.text, "-2*u");
  EXPECT_EQ(p.boundary[1].g.key, "problem.boundary[1].g");
  EXPECT_EQ(p.boundary[2].value.text, "-1.5");

  EXPECT_EQ(s.time.mode, TimeMode::transient);
  EXPECT_EQ(s.stepping.t_end, 0.5);
  EXPECT_EQ(s.stepping.dt, 0.0);
  EXPECT_EQ(s.stepping.scheme, TimeScheme::implicit_euler);
  EXPECT_EQ(s.time.output_every, 10);
  EXPECT_FALSE(s.time.initial.given());  // absent: empty text, the default is the solver's
  EXPECT_EQ(s.output.dir, "runs/ball");
  EXPECT_EQ(s.output.fields, (std::vector<std::string>{"solution", "error", "sdf"}));

  const nlohmann::json j = nlohmann::json::parse(s.resolved_json);
  EXPECT_DOUBLE_EQ(j["discretization"]["delta"].get<double>(), 0.06);
  EXPECT_EQ(j["discretization"]["delta_text"], "3h");
  EXPECT_EQ(j["discretization"]["epsilon_text"], "2.5 h");
  EXPECT_EQ(j["discretization"]["kernel"], "gaussian");
  EXPECT_EQ(j["discretization"]["layer_kernel"], "constant");
  EXPECT_EQ(j["problem"]["formulation"], "vc-nonlocal");
  EXPECT_EQ(j["problem"]["boundary"].size(), 3u);
  EXPECT_EQ(j["problem"]["boundary"][0]["alpha"], 2.0);
  EXPECT_EQ(j["time"]["dt"], "auto");
  EXPECT_EQ(j["geometry"]["region"][1]["name"], "side");
  EXPECT_EQ(j["output"]["fields"].size(), 3u);
  EXPECT_TRUE(j["problem"]["exact"].is_string());
}

TEST(Scene, DefaultsOfAMinimalScene) {
  const Scene s = parse(kBall);
  EXPECT_FALSE(s.has_problem);
  EXPECT_DOUBLE_EQ(s.spec.horizon, 0.06);
  EXPECT_DOUBLE_EQ(s.spec.epsilon, 0.06);
  EXPECT_EQ(s.spec.mu, 0.0);
  EXPECT_EQ(s.spec.kernel, "quintic");
  EXPECT_EQ(s.time.mode, TimeMode::steady);
  EXPECT_EQ(s.output.fields, std::vector<std::string>{"sdf"});
  EXPECT_EQ(s.output.dir, std::filesystem::path("out/scene"));
  const nlohmann::json j = nlohmann::json::parse(s.resolved_json);
  EXPECT_TRUE(j["problem"].is_null());
  EXPECT_EQ(j["discretization"]["delta_text"], "3h");

  const Scene p = parse(kProblem);
  EXPECT_TRUE(p.has_problem);
  EXPECT_EQ(p.output.fields, std::vector<std::string>{"solution"});
  EXPECT_FALSE(p.problem.kappa.given());  // absent keys stay empty (scene.hpp); the JSON shows defaults
  EXPECT_EQ(p.problem.kappa.key, "problem.kappa");
  EXPECT_FALSE(p.problem.exact.given());
  const nlohmann::json pj = nlohmann::json::parse(p.resolved_json);
  EXPECT_EQ(pj["problem"]["kappa"], "1");
  EXPECT_EQ(pj["problem"]["source"], "1");
  EXPECT_TRUE(pj["problem"]["exact"].is_null());
  EXPECT_EQ(pj["time"]["initial"], "0");
}

TEST(Scene, LengthFormsInUnitsOfH) {
  const auto delta = [](const std::string& text) { return parse(kBall + "delta = " + text + "\n").spec.horizon; };
  const auto epsilon = [](const std::string& text) { return parse(kBall + "epsilon = " + text + "\n").spec.epsilon; };
  EXPECT_DOUBLE_EQ(epsilon("\"h\""), 0.02);  // δ = h is refused (no neighbour), ε = h is not
  EXPECT_DOUBLE_EQ(delta("\"2.5h\""), 0.05);
  EXPECT_DOUBLE_EQ(delta("\"1.5 h\""), 0.03);
  EXPECT_DOUBLE_EQ(delta("0.07"), 0.07);
  EXPECT_DOUBLE_EQ(delta("1"), 1.0);
}

TEST(Scene, ShapesReadTheirOwnParameters) {
  const Scene interval = parse("[geometry]\nshape = \"interval\"\nmin = -1\nmax = 1.5\n[discretization]\nh = 0.1\n");
  EXPECT_EQ(interval.geometry.min[0], -1.0);
  EXPECT_EQ(interval.geometry.max[0], 1.5);
  EXPECT_EQ(parse("[geometry]\nshape = \"interval\"\nmin = [-2]\nmax = [3]\n[discretization]\nh = 0.1\n").geometry.min[0], -2.0);
  EXPECT_HAS(error_of("[geometry]\nshape = \"interval\"\nmin = [0, 0, 0]\nmax = 1\n[discretization]\nh = 0.1\n"),
             "scene.toml:3: geometry.min: expected an array of 1 number, got 3 values");
  EXPECT_HAS(error_of("[geometry]\nshape = \"interval\"\nmin = 1\nmax = 1\n[discretization]\nh = 0.1\n"),
             "geometry.max: must be greater than min");
  const Scene box = parse("[geometry]\nshape = \"box\"\nmin = [0, 0, 0]\nmax = [1, 2, 3]\n[discretization]\nh = 0.1\n");
  EXPECT_EQ(box.geometry.max, (Vec3{1.0, 2.0, 3.0}));
  const Scene torus = parse(
      "[geometry]\nshape = \"torus\"\naxis = [1, 0, 0]\nmajor_radius = 1\nminor_radius = 0.3\n[discretization]\nh = "
      "0.1\n");
  EXPECT_EQ(torus.geometry.axis, (Vec3{1.0, 0.0, 0.0}));
  EXPECT_EQ(torus.geometry.minor_radius, 0.3);
  const Scene disc = parse("[geometry]\nshape = \"disc\"\ncenter = [1, 2]\nradius = 0.5\n[discretization]\nh = 0.1\n");
  EXPECT_EQ(disc.geometry.center, (Vec3{1.0, 2.0, 0.0}));
  EXPECT_HAS(error_of("[geometry]\nshape = \"disc\"\ncenter = [1, 2, 3]\nradius = 0.5\n[discretization]\nh = 0.1\n"),
             "scene.toml:3: geometry.center: a disc lies in the plane z = 0");
  EXPECT_HAS(error_of("[geometry]\nshape = \"box\"\nmin = [0, 0, 0]\nradius = 1\n[discretization]\nh = 0.1\n"),
             "geometry.radius: radius is not a parameter of shape = \"box\"");
  EXPECT_HAS(error_of("[geometry]\nshape = \"cylinder\"\nradius = 1\n[discretization]\nh = 0.1\n"),
             "geometry.half_length: required key missing");
  EXPECT_HAS(error_of("[geometry]\nshape = \"ball\"\nradius = -1\n[discretization]\nh = 0.1\n"),
             "scene.toml:3: geometry.radius: must be > 0, got -1");
}

TEST(Scene, MeshPathIsRelativeToTheSceneDirectory) {
  const Scene s = parse(
      "[geometry]\nmesh = \"spot.obj\"\nscale = 2\ntranslate = [1, 0, 0]\nsign = \"winding\"\n"
      "[discretization]\nh = 0.02\n");
  EXPECT_EQ(s.geometry.mesh, kMeshes / "spot.obj");
  EXPECT_TRUE(s.geometry.shape.empty());
  EXPECT_EQ(s.geometry.scale, 2.0);
  EXPECT_EQ(s.geometry.sign, SignSource::winding);

  nlgeo_test::TempDir dir("scene");
  dir.write("part.stl", "");
  const Scene t = parse_scene("[geometry]\nmesh = \"part.stl\"\n[discretization]\nh = 0.02\n", "case.toml", dir.path());
  EXPECT_EQ(t.geometry.mesh, dir.path() / "part.stl");
  EXPECT_EQ(t.output.dir, std::filesystem::path("out/case"));

  const std::string absolute = std::string(NLGEO_SOURCE_DIR "/data/meshes/spot.obj");
  EXPECT_EQ(parse_scene("[geometry]\nmesh = \"" + absolute + "\"\n[discretization]\nh = 0.02\n", "x.toml", dir.path()).geometry.mesh,
            absolute);
}

TEST(Scene, MissingMeshFileNamesTheResolvedPathAndTheKey) {
  const std::string m = input_error_of("[geometry]\nmesh = \"nope.obj\"\n[discretization]\nh = 0.02\n");
  EXPECT_HAS(m, "scene.toml:2: geometry.mesh: mesh file");
  EXPECT_HAS(m, (kMeshes / "nope.obj").string());
  EXPECT_HAS(m, "relative to the scene file's directory");
}

TEST(Scene, LoadSceneReadsTheFileAndResolvesMeshesNextToIt) {
  nlgeo_test::TempDir dir("scene-load");
  dir.write("m.obj", "");
  const auto file = dir.write("run.toml", "[geometry]\nmesh = \"m.obj\"\n[discretization]\nh = 0.1\n");
  const Scene s = load_scene(file, {"discretization.delta=\"2h\""});
  EXPECT_EQ(s.file, file);
  EXPECT_EQ(s.geometry.mesh, dir.path() / "m.obj");
  EXPECT_DOUBLE_EQ(s.spec.horizon, 0.2);
  EXPECT_EQ(s.output.dir, std::filesystem::path("out/run"));
  EXPECT_THROW(load_scene(dir.path() / "missing.toml"), InputError);
  try {
    (void)load_scene(dir.write("bad.toml", "[geometry]\nshape = \"ball\"\nradius = 1\n[discretization]\nh = 0.1\nhh = 1\n"));
    FAIL() << "expected a SceneError";
  } catch (const SceneError& e) {
    EXPECT_HAS(std::string(e.what()), (dir.path() / "bad.toml").string() + ":6: discretization.hh: unknown key");
  }
}

TEST(Scene, UnknownKeySuggestsTheClosestKeyAndGivesItsLine) {
  const std::string m = error_of(kBall + "delta = \"3h\"\ndetla = \"3h\"\n");
  EXPECT_HAS(m, "scene.toml:9: discretization.detla: unknown key; did you mean 'delta'?");
  EXPECT_HAS(m, "(keys of [discretization]: h, delta, epsilon, kernel");
  const std::string far = error_of(kBall + "zzzzzz = 1\n");
  EXPECT_HAS(far, "scene.toml:8: discretization.zzzzzz: unknown key; remove it or fix the spelling (keys of");
  EXPECT_HAS(error_of(kProblem + "alhpa = 1\n"), "scene.toml:17: problem.boundary[0].alhpa: unknown key; did you mean 'alpha'?");
}

TEST(Scene, LineNumberIsTheLineOfTheOffendingKey) {
  const std::string text =
      "# comment\n\n[geometry]\nshape = \"ball\"\n\nradius = 0.5\n\n\n[discretization]\n\n"
      "h = 0.02\n# another\nkernel = \"quintc\"\n";
  const std::string m = error_of(text);
  EXPECT_HAS(m, "scene.toml:13: discretization.kernel:");
  EXPECT_HAS(m, "\"quintc\" is not a known kernel; did you mean 'quintic'?");
  EXPECT_HAS(m, "quintic, constant, linear, gaussian, sign-changing");
}

TEST(Scene, UnknownTableOrTopLevelKey) {
  EXPECT_HAS(error_of(kBall + "[tiem]\nmode = \"steady\"\n"), "scene.toml:8: tiem: unknown table; did you mean 'time'?");
  EXPECT_HAS(error_of("h = 0.1\n" + kBall), "scene.toml:1: h: unknown key at top level; 'h' is a key of [discretization]");
  EXPECT_HAS(error_of(kBall + "[discretization.extra]\nx = 1\n"), "discretization.extra: unknown table");
  EXPECT_HAS(error_of("time = 3\n" + kBall), "scene.toml:1: time: expected a table, got integer 3");
}

TEST(Scene, WrongTypesSayWhatWasExpectedAndWhatWasGiven) {
  EXPECT_HAS(error_of("[geometry]\nshape = \"ball\"\nradius = 1\n[discretization]\nh = \"0.01\"\n"),
             "scene.toml:5: discretization.h: expected a number, got string \"0.01\"; write it without quotes");
  EXPECT_HAS(error_of(kProblem.substr(0, kProblem.find("[[")) + "max_iterations = 2.5\n"),
             "problem.max_iterations: expected an integer, got float 2.5");
  EXPECT_HAS(error_of(kBall + "cut_cells = 1\n"),
             "scene.toml:8: discretization.cut_cells: expected a boolean (true or false), got integer 1");
  EXPECT_HAS(error_of(kBall + "sigma = true\n"), "discretization.sigma: expected a number, got boolean true");
  EXPECT_HAS(error_of(kProblem + "g2 = 1\n"), "problem.boundary[0].g2: unknown key");
  EXPECT_HAS(error_of(kBall + "[output]\nfields = \"sdf\"\n"), "output.fields: expected an array of field names");
  EXPECT_HAS(error_of("[geometry]\nshape = \"ball\"\ncenter = [0, \"a\", 0]\nradius = 1\n[discretization]\nh = 0.1\n"),
             "scene.toml:3: geometry.center[1]: expected a number, got string \"a\"");
  EXPECT_HAS(error_of("[geometry]\nshape = \"ball\"\ncenter = [0, 0]\nradius = 1\n[discretization]\nh = 0.1\n"),
             "geometry.center: expected an array of 3 numbers, got 2 values");
}

TEST(Scene, MissingRequiredKeyTellsWhatToAdd) {
  EXPECT_HAS(error_of("[geometry]\nshape = \"ball\"\nradius = 1\n"),
             "scene.toml: discretization.h: required key missing; add e.g. h = 0.02 under [discretization]");
  EXPECT_HAS(error_of("[geometry]\nshape = \"ball\"\nradius = 1\n[discretization]\nkernel = \"linear\"\n"),
             "scene.toml:4: discretization.h: required key missing");
  EXPECT_HAS(error_of(kBall + "[problem]\nsource = 1\n"),
             "scene.toml:8: problem.boundary: required: at least one [[problem.boundary]] table");
  EXPECT_HAS(error_of(kBall + "[problem]\n[[problem.boundary]]\ntype = \"robin\"\n"),
             "scene.toml:9: problem.boundary[0].alpha: required key missing");
  EXPECT_HAS(error_of(kBall + "[problem]\n[[problem.boundary]]\ntype = \"flux\"\n"), "problem.boundary[0].g: required key missing");
  EXPECT_HAS(error_of(kBall + "[[geometry.region]]\nname = \"a\"\n"), "geometry.region[0].where: required key missing");
}

TEST(Scene, BadLengthSaysHowToWriteOne) {
  const std::string m = error_of(kBall + "delta = \"3k\"\n");
  EXPECT_HAS(m, "scene.toml:8: discretization.delta: \"3k\" is not a length; write a number (world units) or \"3h\" (3 times h)");
  EXPECT_HAS(error_of(kBall + "epsilon = \"-2h\"\n"), "discretization.epsilon: \"-2h\" is not a length");
  EXPECT_HAS(error_of(kBall + "epsilon = -0.1\n"), "discretization.epsilon: must be > 0, got -0.1");
  EXPECT_HAS(error_of(kBall + "mu = true\n"), "discretization.mu: expected a length");
  EXPECT_EQ(parse(kBall + "mu = 0\n").spec.mu, 0.0);
}

TEST(Scene, UnknownNamesListTheKnownOnes) {
  EXPECT_HAS(error_of("[geometry]\nshape = \"sphere\"\nradius = 1\n[discretization]\nh = 0.1\n"),
             "scene.toml:2: geometry.shape: \"sphere\" is not a known shape; use one of them (shapes: interval, disc, "
             "ball, box, cylinder, torus)");
  EXPECT_HAS(error_of(kProblem + "[output]\nfields = [\"sdf\", \"soluton\"]\n"),
             "output.fields: \"soluton\" is not a known field; did you mean 'solution'?");
  EXPECT_HAS(error_of(kBall + "[problem]\nformulation = \"fem\"\n[[problem.boundary]]\ng = 0\n"),
             "scene.toml:9: problem.formulation: \"fem\" is not a known formulation");
  EXPECT_HAS(error_of(kBall + "[problem]\n[[problem.boundary]]\ntype = \"dirichlet\"\n"),
             "problem.boundary[0].type: \"dirichlet\" is not a known boundary type");
  EXPECT_HAS(error_of(kProblem + "[time]\nscheme = \"rk4\"\n"), "time.scheme: \"rk4\" is not a known time scheme");
  for (const std::string kernel : {"quintic", "constant", "linear", "gaussian", "sign-changing"}) {
    EXPECT_EQ(parse(kBall + "kernel = \"" + kernel + "\"\n").spec.kernel, kernel);
  }
}

TEST(Scene, ExpressionThatDoesNotParseNamesItsKeyAndLine) {
  const std::string m = error_of(kProblem + "\n[[problem.boundary]]\nregion = \"top\"\ng = \"sin(x\"\n");
  EXPECT_HAS(m, "scene.toml:20: problem.boundary[1].g: the expression does not parse: ");
  EXPECT_HAS(m, "sin(x");
  EXPECT_HAS(error_of(kProblem + "[time]\ninitial = \"q + 1\"\n"), "time.initial: the expression does not parse");
  // boundary-only variables are not volume variables
  EXPECT_HAS(error_of(kBall + "[problem]\nsource = \"nx\"\n[[problem.boundary]]\ng = 0\n"),
             "scene.toml:9: problem.source: the expression does not parse");
  EXPECT_HAS(error_of(kBall + "[[geometry.region]]\nname = \"a\"\nwhere = \"t > 0\"\n"),
             "geometry.region[0].where: the expression does not parse");
  EXPECT_HAS(error_of(kProblem.substr(0, kProblem.find("[[")) + "kappa = \"\"\n[[problem.boundary]]\ng = 0\n"),
             "problem.kappa: the expression is empty");
  EXPECT_HAS(error_of(kProblem.substr(0, kProblem.find("[[")) + "kappa = [1]\n[[problem.boundary]]\ng = 0\n"),
             "problem.kappa: expected an expression");
}

TEST(Scene, KappaAndInitialStateMustNotReadTime) {
  EXPECT_HAS(error_of(kProblem.substr(0, kProblem.find("[[")) + "kappa = \"1 + t\"\n[[problem.boundary]]\ng = 0\n"),
             "scene.toml:13: problem.kappa: κ must not depend on time t");
  EXPECT_HAS(error_of(kProblem + "[time]\nmode = \"transient\"\ninitial = \"x*t\"\n"), "time.initial: the initial state is at t = 0");
  EXPECT_EQ(parse(kProblem.substr(0, kProblem.find("[[")) + "kappa = \"1 + x\"\n[[problem.boundary]]\ng = \"t*u\"\n").problem.kappa.text,
            "1 + x");
}

TEST(Scene, DgDuOnlyWhenGReadsU) {
  EXPECT_HAS(error_of(kProblem + "dg_du = \"1\"\n"), "scene.toml:17: problem.boundary[0].dg_du: dg_du is only used when g reads u");
  const Scene s = parse(kBall + "[problem]\n[[problem.boundary]]\ng = \"u*u\"\ndg_du = \"2*u\"\n");
  EXPECT_EQ(s.problem.boundary[0].dg_du.text, "2*u");
}

TEST(Scene, KeysOfAnotherBoundaryTypeAreAnError) {
  EXPECT_HAS(error_of(kProblem + "alpha = 2\n"),
             "scene.toml:17: problem.boundary[0].alpha: alpha is only for type = \"robin\"; remove it or set type = "
             "\"robin\"");
  EXPECT_HAS(error_of(kBall + "[problem]\n[[problem.boundary]]\ntype = \"value\"\nvalue = 1\ng = 0\n"),
             "problem.boundary[0].g: g is only for type = \"flux\"");
  EXPECT_HAS(error_of(kBall + "[problem]\n[[problem.boundary]]\ntype = \"robin\"\nalpha = 0\n"),
             "problem.boundary[0].alpha: must be > 0, got 0");
}

TEST(Scene, DuplicateRegionsAreAnError) {
  EXPECT_HAS(error_of(kProblem + "\n[[problem.boundary]]\ng = 0\n"),
             "scene.toml:18: problem.boundary[1].region: region \"*\" already has an entry (problem.boundary[0] at "
             "scene.toml:13)");
  EXPECT_HAS(error_of(kProblem + "[[problem.boundary]]\nregion = \"a\"\ng = 0\n[[problem.boundary]]\nregion = \"a\"\ng = 1\n"),
             "problem.boundary[2].region: region \"a\" already has an entry");
  EXPECT_HAS(error_of(kBall + "[[geometry.region]]\nname = \"a\"\nwhere = \"1\"\n[[geometry.region]]\nname = \"a\"\nwhere = \"x\"\n"),
             "scene.toml:12: geometry.region[1].name: region \"a\" is defined twice (also at scene.toml:9)");
  EXPECT_HAS(error_of(kBall + "[[geometry.region]]\nname = \"*\"\nwhere = \"1\"\n"), "geometry.region[0].name: \"*\" is reserved");
}

TEST(Scene, ExactlyOneOfMeshAndShape) {
  EXPECT_HAS(error_of("[geometry]\nmesh = \"spot.obj\"\nshape = \"ball\"\nradius = 1\n[discretization]\nh = 0.1\n"),
             "scene.toml:3: geometry.shape: both mesh and shape are given; keep one");
  EXPECT_HAS(error_of("[geometry]\nscale = 1\n[discretization]\nh = 0.1\n"),
             "scene.toml:1: geometry: neither mesh nor shape is given; add mesh = ");
  EXPECT_HAS(error_of("[discretization]\nh = 0.1\n"), "scene.toml: geometry: neither mesh nor shape");
  EXPECT_HAS(error_of("[geometry]\nshape = \"ball\"\nradius = 1\nbackend = \"vdb\"\n[discretization]\nh = 0.1\n"),
             "scene.toml:4: geometry.backend: backend is only for mesh geometries");
  EXPECT_HAS(error_of("[geometry]\nmesh = \"spot.obj\"\nradius = 1\n[discretization]\nh = 0.1\n"),
             "geometry.radius: radius is a shape parameter");
}

TEST(Scene, TomlSyntaxErrorGivesItsLine) {
  const std::string m = input_error_of(kBall + "\nkernel = \n");
  EXPECT_HAS(m, "scene.toml:9: TOML syntax error: ");
  EXPECT_HAS(input_error_of("[geometry\n"), "scene.toml:1: TOML syntax error");
}

TEST(Scene, OutputFieldsNeedWhatTheyShow) {
  EXPECT_HAS(error_of(kProblem + "[output]\nfields = [\"error\"]\n"),
             "scene.toml:18: output.fields: \"error\" needs the exact solution; add exact = ");
  EXPECT_HAS(error_of(kBall + "[output]\nfields = [\"sdf\", \"solution\"]\n"),
             "scene.toml:9: output.fields: \"solution\" needs a [problem]");
  EXPECT_HAS(error_of(kBall + "[output]\nfields = [\"kappa\"]\n"), "\"kappa\" needs a [problem]");
  EXPECT_HAS(error_of(kBall + "[output]\nfields = [\"sdf\", \"sdf\"]\n"), "\"sdf\" is listed twice");
  const Scene s = parse(kBall + "[output]\nfields = [\"sdf\", \"normal\", \"layer\", \"phase\", \"region\", \"closest\"]\n");
  EXPECT_EQ(s.output.fields.size(), 6u);
}

TEST(Scene, TransientNeedsAProblem) {
  EXPECT_HAS(error_of(kBall + "[time]\nmode = \"transient\"\n"), "scene.toml:9: time.mode: \"transient\" needs a [problem] to solve");
  EXPECT_EQ(parse(kBall + "[time]\nmode = \"steady\"\n").time.mode, TimeMode::steady);
}

TEST(Scene, RangesOfSolverAndTimeValues) {
  const std::string problem = kProblem.substr(0, kProblem.find("[["));
  const std::string boundary = "[[problem.boundary]]\ng = 0\n";
  EXPECT_HAS(error_of(problem + "tolerance = 1.5\n" + boundary), "problem.tolerance: must be < 1");
  EXPECT_HAS(error_of(problem + "tolerance = 0\n" + boundary), "problem.tolerance: must be > 0");
  EXPECT_HAS(error_of(problem + "max_iterations = -1\n" + boundary), "problem.max_iterations: must be >= 0, got -1");
  EXPECT_HAS(error_of(kProblem + "[time]\ndt = \"fast\"\n"), "time.dt: \"fast\" is not a time step; write a number > 0 or \"auto\"");
  EXPECT_HAS(error_of(kProblem + "[time]\ndt = -1\n"), "time.dt: must be > 0");
  EXPECT_HAS(error_of(kProblem + "[time]\nt_end = 0\n"), "time.t_end: must be > 0");
  EXPECT_HAS(error_of(kProblem + "[time]\nsteady_tolerance = -1\n"), "time.steady_tolerance: must be >= 0");
  EXPECT_HAS(error_of(kProblem + "[time]\noutput_every = 1.0\n"), "time.output_every: expected an integer, got float 1");
  EXPECT_EQ(parse(kProblem + "[time]\nmode = \"transient\"\ndt = 0.001\n").stepping.dt, 0.001);
  EXPECT_HAS(input_error_of(kBall + "h = 0\n"), "scene.toml:8: TOML syntax error");  // a duplicate key
  // A horizon below h gives no point a neighbour; one that overflows is no length.
  EXPECT_HAS(error_of(kBall + "delta = \"0.5h\"\n"), "discretization.delta: the horizon delta = 0.01 is not larger than h = 0.02");
  EXPECT_HAS(error_of(kBall + "delta = \"1h\"\n"), "discretization.delta: the horizon delta = 0.02 is not larger than h = 0.02");
  EXPECT_HAS(error_of("[geometry]\nshape = \"ball\"\nradius = 1\n[discretization]\nh = 1e308\n"),
             "discretization.delta: \"3h\" is not finite");
  EXPECT_HAS(error_of("[geometry]\nshape = \"ball\"\nradius = 1\n[discretization]\nh = -0.1\n"),
             "scene.toml:5: discretization.h: must be > 0, got -0.1");
  EXPECT_HAS(error_of("[geometry]\nshape = \"ball\"\nradius = 1\n[discretization]\nh = inf\n"), "discretization.h: must be finite");
}

// A steady run reads no time-stepping key: one given would be silently ignored, so it is refused
// with the key that makes it count.
TEST(Scene, TimeSteppingKeysOfASteadyRunAreRefusedWithTheModeThatReadsThem) {
  for (const char* key : {"t_end = 0.05", "dt = 0.001", "scheme = \"implicit\"", "output_every = 2", "initial = 0",
                          "steady_tolerance = 1e-6", "force = true"}) {
    const std::string name = std::string(key).substr(0, std::string(key).find(' '));
    const std::string message = error_of(kProblem + "[time]\n" + key + "\n");
    EXPECT_HAS(message, "time." + name + ": is read only by transient runs, and time.mode is \"steady\" (the default)");
    EXPECT_HAS(message, "add mode = \"transient\" under [time]");
    EXPECT_HAS(error_of(kProblem + "[time]\nmode = \"steady\"\n" + key + "\n"), "time." + name + ": is read only by transient runs");
  }
  EXPECT_HAS(error_of(kProblem, {"time.t_end=0.05"}), "--set: time.t_end: is read only by transient runs");
  EXPECT_EQ(parse(kProblem + "[time]\nmode = \"transient\"\nt_end = 0.05\ninitial = 0\n").stepping.t_end, 0.05);
}

TEST(Override, NumbersStringsBooleansAndArrays) {
  const Scene s = parse(
      kProblem, {"discretization.h=0.01", "discretization.delta=4h", "discretization.kernel=\"linear\"", "discretization.cut_cells=false",
                 "geometry.center=[1, 2, 3]", "problem.source=x*y", "problem.boundary[0].g = -2.5"});
  EXPECT_EQ(s.spec.spacing, 0.01);
  EXPECT_DOUBLE_EQ(s.spec.horizon, 0.04);  // unquoted "4h" is not TOML: taken as a string
  EXPECT_EQ(s.spec.kernel, "linear");
  EXPECT_FALSE(s.spec.cut_cells);
  EXPECT_EQ(s.geometry.center, (Vec3{1.0, 2.0, 3.0}));
  EXPECT_EQ(s.problem.source.text, "x*y");
  EXPECT_EQ(s.problem.source.where, "--set");
  EXPECT_EQ(s.problem.boundary[0].g.text, "-2.5");
  const nlohmann::json j = nlohmann::json::parse(s.resolved_json);
  EXPECT_EQ(j["discretization"]["h"], 0.01);
  EXPECT_EQ(j["discretization"]["delta_text"], "4h");
}

TEST(Override, ArrayOfTablesEntryByIndex) {
  const std::string robin = kBall + "[problem]\n[[problem.boundary]]\ntype = \"robin\"\nalpha = 1\n";
  EXPECT_EQ(parse(robin, {"problem.boundary[0].alpha=3"}).problem.boundary[0].alpha, 3.0);
  const std::string m = error_of(robin, {"problem.boundary[1].alpha=3"});
  EXPECT_HAS(m, "--set: problem.boundary[1]: index out of range: there is 1 [[problem.boundary]] table (index 0)");
  EXPECT_HAS(error_of(kBall, {"problem.boundary[0].g=1"}), "--set: problem.boundary: there is no [[problem.boundary]] table");
  EXPECT_HAS(error_of(robin, {"problem.boundary[x].alpha=3"}), "--set: \"problem.boundary[x].alpha\": bad index");
  EXPECT_HAS(error_of(robin, {"problem.boundary[0].alpha=0"}), "--set: problem.boundary[0].alpha: must be > 0");
}

TEST(Override, CreatesMissingTables) {
  const Scene s = parse(kProblem, {"time.mode=transient", "time.t_end=2"});
  EXPECT_EQ(s.time.mode, TimeMode::transient);
  EXPECT_EQ(s.stepping.t_end, 2.0);
  EXPECT_EQ(parse(kBall, {"output.dir=out/x"}).output.dir, std::filesystem::path("out/x"));
  EXPECT_HAS(error_of(kBall, {"time.mode=transient"}), "--set: time.mode: \"transient\" needs a [problem]");
}

TEST(Override, ErrorsAreReportedAtSet) {
  EXPECT_HAS(error_of(kBall, {"discretization.hh=0.1"}), "--set: discretization.hh: unknown key; did you mean 'h'?");
  EXPECT_HAS(error_of(kBall, {"tme.mode=steady"}), "--set: tme: unknown table; did you mean 'time'?");
  EXPECT_HAS(error_of(kBall, {"discretization.h=abc"}), "--set: discretization.h: expected a number, got string \"abc\"");
  EXPECT_HAS(error_of(kBall, {"discretization.delta=3k"}), "--set: discretization.delta: \"3k\" is not a length");
  EXPECT_HAS(error_of(kBall, {"discretization.h"}), "--set: \"discretization.h\": expected key=value");
  EXPECT_HAS(error_of(kBall, {"discretization.h.x=1"}), "--set: discretization.h: is float 0.02, not a table");
  EXPECT_HAS(error_of(kBall, {"discretization..h=1"}), "is not a dotted key");
  // a key the file does not override keeps its file line
  EXPECT_HAS(error_of(kBall + "kernel = \"nope\"\n", {"discretization.h=0.1"}), "scene.toml:8: discretization.kernel:");
}

}  // namespace
}  // namespace nlgeo::app

// ---- The reference: one table per section -----------------------------------------------------

TEST(SceneReference, TheDocumentedTableIsTheKeyTables) {
  // The key table of docs/scenes.md is generated from the key tables (apps/common/scene.cpp), so it
  // cannot drift from what the reader accepts. NLGEO_UPDATE_DOCS=1 rewrites it.
  const std::filesystem::path doc = std::filesystem::path(NLGEO_SOURCE_DIR) / "docs" / "scenes.md";
  std::string text = nlgeo_test::read_bytes(doc);
  const std::string open = "<!-- scene-reference: generated from apps/common/scene.cpp; test_scene checks it -->\n";
  const std::string close = "<!-- /scene-reference -->";
  const std::size_t begin = text.find(open), end = text.find(close);
  ASSERT_NE(begin, std::string::npos) << "docs/scenes.md has no scene-reference block";
  ASSERT_NE(end, std::string::npos);
  const std::string expected = nlgeo::app::scene_reference_markdown();
  if (std::getenv("NLGEO_UPDATE_DOCS") != nullptr) {
    text.replace(begin + open.size(), end - begin - open.size(), expected);
    nlgeo_test::write_bytes(doc, text);  // rewritten, then compared like any run
  }
  EXPECT_EQ(text.substr(begin + open.size(), end - begin - open.size()), expected)
      << "the scene reference of docs/scenes.md is out of date: run NLGEO_UPDATE_DOCS=1 build/tests/test_scene "
         "--gtest_filter=SceneReference.*";
}

TEST(SceneReference, EveryKeyIsReadAndEveryReadKeyIsDocumented) {
  // A key the reference lists is accepted (no unknown-key error) and one it does not list is not:
  // the reader's key lists are the tables'.
  for (const nlgeo::app::SceneKey& k : nlgeo::app::scene_keys()) {
    if (k.table != "discretization" && k.table != "time" && k.table != "problem") continue;
    if (k.key == "boundary") continue;
    const std::string base =
        "[geometry]\nshape = \"ball\"\nradius = 0.5\n[discretization]\nh = 0.1\n[problem]\n"
        "[[problem.boundary]]\ng = 0\n";
    try {
      (void)nlgeo::app::parse_scene(base, "keys.toml", {}, {k.table + "." + k.key + "=1"});
    } catch (const nlgeo::app::SceneError& e) {
      EXPECT_EQ(std::string(e.what()).find("unknown key"), std::string::npos) << k.table << "." << k.key << ": " << e.what();
    }
    try {
      (void)nlgeo::app::parse_scene(base, "keys.toml", {}, {k.table + "." + k.key + "_x=1"});
      ADD_FAILURE() << k.table << "." << k.key << "_x was accepted";
    } catch (const nlgeo::app::SceneError& e) {
      EXPECT_NE(std::string(e.what()).find("unknown key"), std::string::npos) << e.what();
    }
  }
}
