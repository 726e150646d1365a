// End-to-end `nlgeo solve` on the meshes users bring: faces with no area, parts thinner than the
// horizon, gaps narrower than it, open surfaces. Each mesh is made here, with a property known by
// construction (a sphere's own fan against the same sphere with collapsed pole faces, two blocks
// whose exact solutions are the constants their fixed values set), and each run is compared with
// that property or with a refinement order. The manufactured problem is the flux/Robin one of
// data/scenes/manufactured_torus.toml: u* = sin 2x + z cos 3y + xy, g = ∇u*·n + u* − u.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>
#include <vector>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/mesh_io.hpp>

#include "tests/test_support.hpp"

namespace {

namespace fs = std::filesystem;
using nlgeo_test::read_bytes;
using nlgeo_test::run_nlgeo;
using nlgeo_test::RunResult;
using nlgeo_test::TempDir;
using nlohmann::json;

/// The manufactured problem's [problem] and [output] tables.
const std::string kManufactured =
    "[problem]\nsource = \"4*sin(2*x) + 9*z*cos(3*y)\"\nexact = \"sin(2*x) + z*cos(3*y) + x*y\"\n"
    "[[problem.boundary]]\ntype = \"flux\"\n"
    "g = \"(2*cos(2*x) + y)*nx + (-3*z*sin(3*y) + x)*ny + cos(3*y)*nz + (sin(2*x) + z*cos(3*y) + x*y) - u\"\ndg_du = -1\n"
    "[output]\nfields = [\"solution\"]\n";

/// Solves `scene_text` (written to DIR/scene.toml beside its mesh) and returns its report.
json solve_scene(const TempDir& dir, const std::string& name, const std::string& scene_text, const std::vector<std::string>& set = {}) {
  const fs::path scene = dir.write(name + ".toml", scene_text);
  std::vector<std::string> args{"solve", scene.string(), "--out", (dir.path() / name).string(), "--quiet"};
  for (const std::string& s : set) args.insert(args.end(), {"--set", s});
  const RunResult r = run_nlgeo(dir.path(), args);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  if (r.exit_code != 0) return json::object();
  return json::parse(read_bytes(dir.path() / name / "report.json"));
}

std::string mesh_scene(const fs::path& mesh, double h, const std::string& geometry_extra = {}) {
  return "[geometry]\nmesh = \"" + mesh.string() + "\"\n" + geometry_extra + "[discretization]\nh = " + std::to_string(h) + "\n" +
         kManufactured;
}

/// A latitude–longitude sphere of `around` × `rings` quads, each split in two, outward. With
/// `collapsed_poles` each pole is a ring of `around` copies of the pole point, as some exporters
/// write a UV sphere: every pole quad then splits into a face of zero area and a good one.
std::string uv_sphere_obj(double radius, int around, int rings, bool collapsed_poles) {
  std::string obj;
  auto vertex = [&](double theta, double phi) {
    obj += "v " + std::to_string(radius * std::sin(theta) * std::cos(phi)) + " " +
           std::to_string(radius * std::sin(theta) * std::sin(phi)) + " " + std::to_string(radius * std::cos(theta)) + "\n";
  };
  // Rings 0 .. rings of `around` vertices each (ring 0 and `rings` at the poles).
  for (int i = 0; i <= rings; ++i)
    for (int j = 0; j < around; ++j) {
      const bool pole = i == 0 || i == rings;
      vertex(std::numbers::pi * i / rings, pole ? 0.0 : 2.0 * std::numbers::pi * j / around);
    }
  auto id = [&](int i, int j) { return i * around + (j % around) + 1; };
  auto face = [&](int a, int b, int c) { obj += "f " + std::to_string(a) + " " + std::to_string(b) + " " + std::to_string(c) + "\n"; };
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < around; ++j) {
      const int a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      if (!collapsed_poles && i == 0) {
        face(id(0, 0), b, c);  // one pole vertex, a fan
      } else if (!collapsed_poles && i == rings - 1) {
        face(a, id(rings, 0), d);
      } else {
        face(a, b, c);
        face(a, c, d);
      }
    }
  return obj;
}

// Faces of zero area at a sphere's poles (a UV sphere's collapsed quads, 2 × 32 of them) made the
// mesh look open: its sign came from the winding number and its surface stayed the polyhedron.
// Absorbed, the run is the clean fan's, to round-off.
TEST(DegenerateFaces, AtTheSpherePolesChangeNothing) {
  const TempDir dir("dirty-degenerate");
  const fs::path fan = dir.write("fan.obj", uv_sphere_obj(0.6, 32, 16, false));
  const fs::path collapsed = dir.write("collapsed.obj", uv_sphere_obj(0.6, 32, 16, true));
  const json clean = solve_scene(dir, "fan", mesh_scene(fan, 0.06));
  const json dirty = solve_scene(dir, "collapsed", mesh_scene(collapsed, 0.06));
  const json repaired = solve_scene(dir, "repaired", mesh_scene(collapsed, 0.06, "repair = true\n"));
  ASSERT_FALSE(clean.empty() || dirty.empty() || repaired.empty());
  EXPECT_EQ(dirty["surface"]["kind"], "smooth") << dirty["surface"].dump();
  const double l2 = clean["errors"]["l2"], dirty_l2 = dirty["errors"]["l2"], repaired_l2 = repaired["errors"]["l2"];
  EXPECT_NEAR(dirty_l2, l2, 1e-6 * l2) << "the absorbed mesh is the fan";
  EXPECT_NEAR(dirty_l2, repaired_l2, 1e-6 * l2);
  EXPECT_EQ(dirty["mesh"]["preparation"]["degenerate_faces_absorbed"]["faces"], 64);
  EXPECT_EQ(dirty["mesh"]["degenerate_faces"], 0) << "the check is of the mesh the run uses";
  bool said = false;
  for (const json& w : dirty["warnings"]) said = said || w.get<std::string>().find("absorbed 64 faces with no area") != std::string::npos;
  EXPECT_TRUE(said) << dirty["warnings"].dump();
}

/// An icosphere of radius 0.6 with the faces removed whose centroid is within `radius` of
/// each seed direction: holes of a few rings of faces each, as a scan leaves them.
nlgeo::TriangleMesh sphere_with_holes(const std::vector<nlgeo::Vec3>& seeds, double radius) {
  using nlgeo::operator*;
  using nlgeo::operator-;
  const nlgeo::TriangleMesh ball = nlgeo::tessellate_ball({0.0, 0.0, 0.0}, 0.6, 4);
  nlgeo::TriangleMesh open = ball;
  open.triangles.clear();
  open.triangle_region.clear();
  for (std::size_t t = 0; t < ball.triangles.size(); ++t) {
    const nlgeo::Vec3 c = nlgeo::triangle_centroid(ball, static_cast<int>(t));
    bool cut = false;
    for (const nlgeo::Vec3& d : seeds) cut = cut || nlgeo::norm(c - (0.6 / nlgeo::norm(d)) * d) < radius;
    if (cut) continue;
    open.triangles.push_back(ball.triangles[t]);
    open.triangle_region.push_back(0);
  }
  return open;
}

// Across a hole the winding number closes the domain, but s is the distance to the triangles:
// the layer misses the cap, and the error grows as h falls. Filled, the sphere with holes
// converges as the closed one does.
TEST(OpenSurfaces, SmallHolesAreFilledAndTheSolveConvergesAsOnTheClosedPart) {
  const TempDir dir("dirty-holes");
  const std::vector<nlgeo::Vec3> seeds{{1, 0.2, 0.1}, {-0.3, 1, 0.2}, {0.1, -0.4, -1}, {-1, -0.7, 0.6}};
  const fs::path holed = dir.path() / "holed.obj";
  nlgeo::save_mesh(holed, sphere_with_holes(seeds, 0.12));
  const fs::path closed = dir.path() / "closed.obj";
  nlgeo::save_mesh(closed, nlgeo::tessellate_ball({0.0, 0.0, 0.0}, 0.6, 4));
  std::vector<double> filled_l2, open_l2, closed_l2;
  for (const double h : {0.08, 0.04}) {
    const std::string tag = std::to_string(static_cast<int>(std::lround(1.0 / h)));
    const json filled = solve_scene(dir, "filled" + tag, mesh_scene(holed, h));
    const json left_open = solve_scene(dir, "open" + tag, mesh_scene(holed, h, "fill_holes = \"none\"\n"));
    const json whole = solve_scene(dir, "closed" + tag, mesh_scene(closed, h));
    ASSERT_FALSE(filled.empty() || left_open.empty() || whole.empty());
    EXPECT_EQ(filled["mesh"]["preparation"]["holes_filled"], 4) << filled["mesh"]["preparation"].dump();
    EXPECT_TRUE(filled["mesh"]["closed"].get<bool>());
    EXPECT_EQ(filled["surface"]["kind"], "smooth");
    for (const json& hole : filled["mesh"]["preparation"]["holes"]) {
      EXPECT_GT(hole["area"].get<double>(), 0.0);
      EXPECT_LT(hole["plane_distance"].get<double>(), 0.05) << "a faired cap of a 0.12 hole on a sphere of radius 0.6 bulges ~0.012";
    }
    filled_l2.push_back(filled["errors"]["l2"]);
    open_l2.push_back(left_open["errors"]["l2"]);
    closed_l2.push_back(whole["errors"]["l2"]);
  }
  std::printf("[ holes ] L2 at h = 0.08, 0.04: filled %.3e, %.3e; left open %.3e, %.3e; closed sphere %.3e, %.3e\n", filled_l2[0],
              filled_l2[1], open_l2[0], open_l2[1], closed_l2[0], closed_l2[1]);
  const double order = std::log2(filled_l2[0] / filled_l2[1]);
  EXPECT_GE(order, 1.5) << "filled L2 " << filled_l2[0] << " -> " << filled_l2[1];
  EXPECT_LT(filled_l2[1], 1.5 * closed_l2[1]) << "the closed sphere's L2 " << closed_l2[1];
  EXPECT_GT(open_l2[1], 3.0 * filled_l2[1]) << "left open: L2 " << open_l2[0] << " -> " << open_l2[1];
}

/// Two boxes [-0.9, -w/2] and [w/2, 0.9] × [-0.4, 0.4]² (faces of 0.1 squares), apart by w.
nlgeo::TriangleMesh two_blocks(double w) {
  return nlgeo_test::merge(
      {nlgeo::tessellate_box({-0.9, -0.4, -0.4}, {-0.5 * w, 0.4, 0.4}), nlgeo::tessellate_box({0.5 * w, -0.4, -0.4}, {0.9, 0.4, 0.4})});
}

// Two blocks 0.02 apart, one held at 1 and the other at 0 on their far faces, insulated elsewhere:
// the exact solution is 1 | 0. With δ = 0.094 the horizon reaches across the gap; the pairs that
// do are cut (their segment leaves Ω), so nothing crosses it.
TEST(Gaps, BodiesCloserThanTheHorizonExchangeNothingAcrossTheVoid) {
  const TempDir dir("dirty-gap");
  const fs::path mesh = dir.path() / "blocks.obj";
  nlgeo::save_mesh(mesh, two_blocks(0.02));
  const std::string scene = "[geometry]\nmesh = \"" + mesh.string() +
                            "\"\n[[geometry.region]]\nname = \"hot\"\nwhere = \"x < -0.89\"\n[[geometry.region]]\nname = \"cold\"\n"
                            "where = \"x > 0.89\"\n[discretization]\nh = 0.03125\n[problem]\nexact = \"x < 0 ? 1 : 0\"\n"
                            "[[problem.boundary]]\nregion = \"hot\"\ntype = \"value\"\nvalue = 1\n"
                            "[[problem.boundary]]\nregion = \"cold\"\ntype = \"value\"\nvalue = 0\n"
                            "[[problem.boundary]]\nregion = \"*\"\ng = 0\n[output]\nfields = [\"solution\"]\n";
  const json cut = solve_scene(dir, "cut", scene);
  const json through = solve_scene(dir, "through", scene, {"discretization.line_of_sight=false"});
  ASSERT_FALSE(cut.empty() || through.empty());
  EXPECT_LT(cut["errors"]["linf"].get<double>(), 1e-8) << "1 | 0 to the solver's tolerance";
  EXPECT_LT(std::abs(cut["flux"]["hot"].get<double>()), 1e-9);
  EXPECT_GT(through["errors"]["linf"].get<double>(), 0.3) << "without line of sight heat crosses the gap";
  const json* op = nullptr;
  for (const json& s : cut["stages"])
    if (s["stage"] == "operator") op = &s;
  ASSERT_NE(op, nullptr);
  EXPECT_GT((*op)["cut_pairs"].get<long>(), 10000) << op->dump();
  for (const json& w : cut["warnings"]) EXPECT_EQ(w.get<std::string>().find("gap"), std::string::npos) << w;
  bool warned = false;
  for (const json& w : through["warnings"]) warned = warned || w.get<std::string>().find("gap") != std::string::npos;
  EXPECT_TRUE(warned) << through["warnings"].dump();
}

/// A closed n-sided prism of circumradius r along z from z0 to z1, outward.
nlgeo::TriangleMesh prism(int sides, double r, double z0, double z1) {
  nlgeo::TriangleMesh m;
  m.region_names = {"surface"};
  for (const double z : {z0, z1})
    for (int k = 0; k < sides; ++k) {
      const double a = 2.0 * std::numbers::pi * k / sides + 0.3;
      m.vertices.push_back({r * std::cos(a), r * std::sin(a), z});
    }
  const int bottom = 2 * sides, top = 2 * sides + 1;
  m.vertices.push_back({0.0, 0.0, z0});
  m.vertices.push_back({0.0, 0.0, z1});
  for (int k = 0; k < sides; ++k) {
    const int next = (k + 1) % sides;
    m.triangles.push_back({k, next, sides + next});
    m.triangles.push_back({k, sides + next, sides + k});
    m.triangles.push_back({bottom, next, k});
    m.triangles.push_back({top, sides + k, sides + next});
  }
  m.triangle_region.assign(m.triangles.size(), 0);
  return m;
}

// A pentagonal rod of radius 0.05 standing out of a block (the two overlap: a self-intersecting
// union), with δ = 3h above the rod's radius: the rows in the rod see its five facets around
// them. They lose flux all round; read at one foot point or through the affine model of three
// facets, the data carried an O(1) error there (before: L2 0.061 -> 0.17, Linf 0.28 -> 0.59 from
// h = 0.04 to 0.02); split over the facets up to the medial surface it converges without spikes.
TEST(ThinParts, ALimbThinnerThanTheHorizonConvergesWithoutSpikes) {
  const TempDir dir("dirty-limb");
  const nlgeo::TriangleMesh mesh =
      nlgeo_test::merge({nlgeo::tessellate_box({-0.4, -0.4, -0.8}, {0.4, 0.4, 0.0}), prism(5, 0.05, -0.2, 0.9)});
  const fs::path file = dir.path() / "limb.obj";
  nlgeo::save_mesh(file, mesh);
  std::vector<double> l2, linf;
  for (const double h : {0.04, 0.02}) {
    const json r = solve_scene(dir, "limb" + std::to_string(static_cast<int>(1.0 / h)), mesh_scene(file, h));
    ASSERT_FALSE(r.empty());
    l2.push_back(r["errors"]["l2"]);
    linf.push_back(r["errors"]["linf"]);
    EXPECT_TRUE(r["errors"].contains("linf_at")) << "the place of the largest error is reported";
  }
  EXPECT_LT(linf[1], linf[0]) << "Linf " << linf[0] << " -> " << linf[1];
  EXPECT_LE(linf[1], 30.0 * l2[1]) << "Linf " << linf[1] << " against L2 " << l2[1];
  EXPECT_GE(std::log2(l2[0] / l2[1]), 1.0) << "L2 " << l2[0] << " -> " << l2[1];
}

}  // namespace
