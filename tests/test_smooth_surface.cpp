// The smooth surface through a mesh's vertices (geometry/smooth_surface): planar parts unchanged,
// no cracks, faster convergence to the true shape than the polyhedron (orders from the coarse
// end of `nlgeo verify surface`), a sign that holds on meshes too coarse for their bends, and a
// band moved onto it exactly as queries are, for any thread count.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <random>
#include <unordered_map>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/mesh_io.hpp>
#include <nlgeo/geometry/smooth_surface.hpp>
#include <nlgeo/geometry/surface_domain.hpp>
#include <nlgeo/geometry/surface_study.hpp>
#include <nlgeo/nonlocal/verification.hpp>

#include "tests/test_support.hpp"

namespace nlgeo {
namespace {

// A polyhedral part's smooth surface is the polyhedron: planar faces, straight creases.
void expect_unchanged(const TriangleMesh& mesh, double tolerance) {
  const ExactDistance exact(mesh);
  const SmoothSurface smooth(mesh, exact, 30.0);
  EXPECT_GT(smooth.crease_edges(), 0);
  EXPECT_LT(smooth.max_deviation(), tolerance);
  EXPECT_EQ(smooth.straightened(), 0);
  EXPECT_NEAR(smooth.volume(), signed_volume(mesh), tolerance);
  EXPECT_NEAR(smooth.area(), surface_area(mesh), tolerance);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(-0.2, 1.2);
  for (int i = 0; i < 2000; ++i) {
    const Vec3 x{unit(rng), unit(rng), unit(rng)};
    const SurfacePoint f = exact.query(x), s = smooth.query(x);
    ASSERT_NEAR(s.s, f.s, tolerance) << "at " << x[0] << " " << x[1] << " " << x[2];
    ASSERT_LT(norm(s.closest - f.closest), 10.0 * tolerance);
  }
}

TEST(SmoothSurface, PlanarFacesAndStraightCreasesStayAsTheyAre) {
  expect_unchanged(tessellate_box({0.1, 0.2, 0.0}, {0.9, 0.7, 0.3}), 1e-14);
  // The bracket is turned off the axes; its faces are planar to 3e-8 in angle (measured from its
  // facets), so its vertices' normals differ by that much and the patches bulge by 3e-9.
  expect_unchanged(load_mesh(nlgeo_test::bundled("l_bracket.obj")), 1e-7);
}

TEST(SmoothSurface, ACadTessellationDoesNotBulge) {
  // The plate: long triangles across flat faces and along the rulings of its blends, next to the
  // short ones of the blends' ends and the holes. Only the holes and blends may bend: the area
  // moves by 0.04% and the volume by 0.22% (measured); the long edges stay straight.
  const TriangleMesh mesh = load_mesh(nlgeo_test::bundled("plate_holes.STL"));
  const ExactDistance exact(mesh);
  const SmoothSurface smooth(mesh, exact, 30.0);
  EXPECT_NEAR(smooth.area(), surface_area(mesh), 2e-3 * surface_area(mesh));
  EXPECT_NEAR(smooth.volume(), signed_volume(mesh), 5e-3 * signed_volume(mesh));
  EXPECT_LT(smooth.max_deviation(), 1.0);  // mm, on a 203 × 305 × 12.7 mm plate
  EXPECT_LE(smooth.straightened(), 8);
}

TEST(SmoothSurface, NeighbouringPatchesMeetWithoutCracks) {
  for (const TriangleMesh& mesh : {tessellate_torus({0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 1.0, 0.4, 48, 16),
                                   load_mesh(nlgeo_test::bundled("spot.obj")), tessellate_cylinder({0.0, 0.0, 0.0}, 0.5, 0.6, 32)}) {
    const ExactDistance exact(mesh);
    const SmoothSurface smooth(mesh, exact, 30.0);
    EXPECT_GT(smooth.max_deviation(), 1e-4);
    // Each edge's curve seen from both of its triangles, at s = 1/4, 1/2, 3/4.
    std::unordered_map<std::uint64_t, std::pair<int, int>> first;  // edge → (triangle, local edge)
    double worst = 0.0;
    int shared = 0;
    const auto along = [&](int t, int k, double s) {  // (u, v) of edge k at s: (s, 0), (1 − s, s), (0, 1 − s)
      return k == 0 ? smooth.point(t, s, 0.0) : k == 1 ? smooth.point(t, 1.0 - s, s) : smooth.point(t, 0.0, 1.0 - s);
    };
    for (int t = 0; t < static_cast<int>(mesh.triangles.size()); ++t) {
      for (int k = 0; k < 3; ++k) {
        const int a = mesh.triangles[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)];
        const int b = mesh.triangles[static_cast<std::size_t>(t)][static_cast<std::size_t>((k + 1) % 3)];
        const auto key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) | static_cast<std::uint64_t>(std::max(a, b));
        const auto it = first.find(key);
        if (it == first.end()) {
          first[key] = {t, k};
          continue;
        }
        ++shared;
        for (double s : {0.25, 0.5, 0.75})  // the other triangle runs the edge the other way
          worst = std::max(worst, norm(along(t, k, s) - along(it->second.first, it->second.second, 1.0 - s)));
      }
    }
    EXPECT_EQ(static_cast<std::size_t>(shared) * 2, mesh.triangles.size() * 3);  // closed: every edge seen twice
    EXPECT_LT(worst, 1e-14);
  }
}

// The coarse pair of each shape of `nlgeo verify surface`: the smooth surface converges at the
// orders of its construction (distance 4 with exact normals, ≥ 3 with fitted ones; normals ≥ 2;
// curvature 2; volume 4) where the polyhedron gives 2, 1, ≤ 1 and 2, and is far closer already.
TEST(SmoothSurface, ConvergesToTheTrueShapeFasterThanThePolyhedron) {
  for (const auto& [shape, coarse] :
       std::vector<std::pair<std::string, int>>{{"ball", 8}, {"ellipsoid", 8}, {"torus", 16}, {"cylinder", 8}}) {
    const std::vector<SurfaceRecord> r = surface_study(shape, {coarse, 2 * coarse}, 8000);
    ASSERT_EQ(r.size(), 2U);
    const SurfaceErrors& flat = r[1].flat;
    const SurfaceErrors& smooth = r[1].smooth;
    SCOPED_TRACE(shape);
    EXPECT_GT(smooth.order_s, 3.0);
    EXPECT_GT(smooth.order_normal, 2.0);
    EXPECT_GT(smooth.order_curvature, 1.7);
    EXPECT_GT(smooth.order_volume, 3.5);
    EXPECT_LT(flat.order_s, 2.3);  // the polyhedron's second order, for contrast
    EXPECT_LT(smooth.s_max, flat.s_max / 10.0);
    EXPECT_LT(smooth.normal_max, flat.normal_max / 5.0);
    EXPECT_LT(smooth.volume, flat.volume / 20.0);
  }
}

// The coarse pairs of `nlgeo verify mesh` on meshes whose truth is known, read as their smooth
// surface with its own normals (u* exact for it): second order (measured 2.10 for the ellipsoid,
// 1.71 and 2.23 for the cylinder, whose crease rims split the layer).
TEST(SmoothSurface, AManufacturedProblemConvergesOnItAtSecondOrder) {
  const auto ellipsoid =
      verify_mesh(tessellate_ellipsoid({0.0, 0.0, 0.0}, {0.5, 0.35, 0.25}, 16), "ellipsoid", "surface", "consistent", {1.0 / 16, 1.0 / 24});
  EXPECT_GT(ellipsoid[1].order_l2, 1.7) << ellipsoid[0].l2 << " -> " << ellipsoid[1].l2;
  const auto cylinder =
      verify_mesh(tessellate_cylinder({0.0, 0.0, 0.0}, 0.4, 0.4, 64), "cylinder", "surface", "consistent", {1.0 / 16, 1.0 / 32});
  EXPECT_GT(cylinder[1].order_l2, 1.6) << cylinder[0].l2 << " -> " << cylinder[1].l2;
  EXPECT_LT(cylinder[1].l2, 3e-4);
}

TEST(SmoothSurface, TheEllipsoidTruthIsOnTheSurfaceAndNormal) {
  const Vec3 e{1.0, 0.7, 0.5};
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> unit(-1.2, 1.2);
  for (int i = 0; i < 500; ++i) {
    const Vec3 x{unit(rng), 0.75 * unit(rng), 0.55 * unit(rng)};
    double mean = 0.0, gaussian = 0.0;
    const SurfacePoint q = ellipsoid_truth(e, x, &mean, &gaussian);
    if (std::abs(q.s) > 0.1) continue;
    const Vec3 p = q.closest;
    EXPECT_NEAR(p[0] * p[0] / 1.0 + p[1] * p[1] / 0.49 + p[2] * p[2] / 0.25, 1.0, 1e-12);
    EXPECT_LT(norm(cross(x - p, q.normal)), 1e-10);  // x − p along the normal
    EXPECT_GT(mean, 0.0);
    EXPECT_GT(gaussian, 0.0);
  }
}

TEST(SmoothSurface, TheSignHoldsOnMeshesTooCoarseForTheirBends) {
  // A cube pushed onto a sphere with every edge read as smooth: bends of 70° per edge.
  const TriangleMesh mesh = tessellate_ellipsoid({0.0, 0.0, 0.0}, {1.0, 1.0, 1.0}, 2);
  const ExactDistance exact(mesh);
  const SmoothSurface smooth(mesh, exact, 179.0);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(-1.5, 1.5);
  int compared = 0;
  for (int i = 0; i < 4000; ++i) {
    const Vec3 x{unit(rng), unit(rng), unit(rng)};
    const SurfacePoint f = exact.query(x), s = smooth.query(x);
    ASSERT_TRUE(std::isfinite(s.s) && all_finite(s.normal) && std::abs(norm(s.normal) - 1.0) < 1e-9);
    if (std::abs(f.s) <= 2.0 * smooth.max_deviation()) continue;
    ++compared;
    ASSERT_EQ(s.s < 0.0, f.s < 0.0) << "at " << x[0] << " " << x[1] << " " << x[2];
  }
  EXPECT_GT(compared, 1000);
}

TEST(SmoothSurface, ABandMovesOntoItAsQueriesDoForAnyThreadCount) {
  const TriangleMesh mesh = load_mesh(nlgeo_test::bundled("spot.obj"));
  const ExactDistance exact(mesh);
  const SmoothSurface smooth(mesh, exact, 30.0);
  const DistanceBandOptions options{.voxel = 0.05, .half_width = 0.15};
  DistanceBand one = build_distance_band(mesh, options, &exact), two = one;
  {
    const tbb::global_control threads(tbb::global_control::max_allowed_parallelism, 1);
    project_band(smooth, mesh, one);
  }
  {
    const tbb::global_control threads(tbb::global_control::max_allowed_parallelism, 2);
    project_band(smooth, mesh, two);
  }
  ASSERT_EQ(one.s, two.s);
  ASSERT_EQ(one.triangle, two.triangle);
  for (std::size_t a = 0; a < one.s.size(); a += 97) {
    const SurfacePoint q = smooth.query(one.active.position(a));
    // The band starts from its own flat closest triangle (a neighbour where the flat foot is on
    // a shared edge): the same foot to round-off.
    ASSERT_NEAR(q.s, one.s[a], 1e-12);
    ASSERT_LT(norm(q.closest - one.closest[a]), 1e-10);
  }
}

TEST(SurfaceDomain, OneCallGivesTheSmoothBallItsDistanceNormalAndCurvature) {
  // prepare_surface_domain on a closed ball mesh picks the smooth surface (auto), and the field a
  // problem reads then has the ball's distance to the smooth surface's accuracy (5.7e-8 at n = 64
  // in verify surface; an icosphere of 5 120 triangles here), its normal, and curvature 1/R at the closest point.
  SurfaceDomainOptions options;
  options.band = {.voxel = 0.05, .half_width = 0.2, .closest_points = true};
  options.surface = SurfaceChoice::automatic;
  const auto domain = prepare_surface_domain(tessellate_ball({0.0, 0.0, 0.0}, 1.0, 4), options, false, true);
  ASSERT_TRUE(domain->smooth());
  ASSERT_NE(domain->smooth_surface(), nullptr);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst_s = 0.0, worst_n = 0.0, worst_h = 0.0;
  for (int k = 0; k < 200; ++k) {
    Vec3 d{u(rng), u(rng), u(rng)};
    if (norm(d) < 1e-3) continue;
    const Vec3 x = (1.0 + 0.15 * u(rng)) / norm(d) * d;
    const SurfacePoint q = domain->field().query(x);
    worst_s = std::max(worst_s, std::abs(q.s - (norm(x) - 1.0)));
    worst_n = std::max(worst_n, norm(q.normal - (1.0 / norm(x)) * x));
    worst_h = std::max(worst_h, std::abs(domain->curvature(q.triangle, q.closest).mean - 1.0));
  }
  EXPECT_LT(worst_s, 2e-5);  // measured 1.9e-6; the polyhedron is ~1e-3 off
  EXPECT_LT(worst_n, 1e-3);  // 8.1e-5
  EXPECT_LT(worst_h, 2e-2);  // 4.4e-3
  // The same mesh opened (one triangle removed) is not closed: auto keeps the polyhedron.
  TriangleMesh open = tessellate_ball({0.0, 0.0, 0.0}, 1.0, 2);
  open.triangles.pop_back();
  open.triangle_region.pop_back();
  EXPECT_FALSE(SurfaceDomain(open, options).smooth());
}

TEST(SurfaceDomain, RegionRulesApplyInOrderAndALaterRuleWins) {
  TriangleMesh box = tessellate_box({0.0, 0.0, 0.0}, {1.0, 1.0, 1.0});
  box.region_names = {"rest", "top", "top-right"};
  const std::vector<TriangleRegionRule> rules{{1, [](const Vec3&, const Vec3& n) { return n[2] > 0.9; }},
                                              {2, [](const Vec3& c, const Vec3& n) { return n[2] > 0.9 && c[0] > 0.5; }}};
  const std::vector<std::int64_t> count = apply_region_rules(box, rules);
  const auto faces = static_cast<std::int64_t>(box.triangles.size());
  ASSERT_EQ(count.size(), 3U);
  EXPECT_EQ(count[1] + count[2], faces / 6);  // the top face
  EXPECT_EQ(count[2], faces / 12);            // its right half
  EXPECT_EQ(count[0], faces - faces / 6);
  EXPECT_THROW(apply_region_rules(box, {{3, [](const Vec3&, const Vec3&) { return true; }}}), ParameterError);
}

}  // namespace
}  // namespace nlgeo
