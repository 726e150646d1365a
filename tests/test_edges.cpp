// Sharp edges and corners (nonlocal/consistent_layer, docs/design.md section 6): the analytic box
// and cylinder, axis-aligned and turned off the grid axes, at the coarse end of `nlgeo verify
// box|cylinder|box-turned|cylinder-turned`; the faces the shapes report; and the default
// treatment's definiteness for κ contrasts up to 1e6.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <string>
#include <vector>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/mesh_faces.hpp>
#include <nlgeo/geometry/mesh_io.hpp>
#include <nlgeo/nonlocal/consistent_layer.hpp>
#include <nlgeo/nonlocal/problem.hpp>
#include <nlgeo/nonlocal/solver.hpp>
#include <nlgeo/nonlocal/verification.hpp>

#include "tests/test_support.hpp"

namespace nlgeo {
namespace {

double order(double coarse, double fine, double ratio) { return std::log(coarse / fine) / std::log(ratio); }

// The faces of a shape bound its distance: inside, |s| is the distance to the nearest face; each
// face's extension is a signed distance whose gradient is its normal.
TEST(Faces, EveryInsidePointIsAsFarFromItsNearestFaceAsFromTheSurface) {
  std::vector<std::unique_ptr<AnalyticShape>> shapes;
  for (const char* name : {"box", "cylinder", "box-turned", "cylinder-turned"}) shapes.push_back(verification_shape(name));
  for (const auto& shape : shapes) {
    ASSERT_GT(shape->face_count(), 0) << shape->name();
    const BoundingBox b = shape->bounds();
    int inside = 0;
    for (int i = 0; i < 4000; ++i) {
      const double u = std::fmod(0.618034 * i, 1.0), v = std::fmod(0.754878 * i, 1.0), w = std::fmod(0.569840 * i, 1.0);
      const Vec3 x{b.min[0] + u * (b.max[0] - b.min[0]), b.min[1] + v * (b.max[1] - b.min[1]), b.min[2] + w * (b.max[2] - b.min[2])};
      const SurfacePoint q = shape->query(x);
      if (q.s >= 0.0) continue;
      ++inside;
      double nearest = 1e300;
      for (int f = 0; f < shape->face_count(); ++f) {
        const FaceSample fs = shape->face_query(f, x);
        EXPECT_LE(fs.s, 1e-12) << shape->name() << " face " << f;  // Ω is on the inner side of every face
        EXPECT_GE(fs.distance, std::abs(fs.s) - 1e-12);
        EXPECT_NEAR(norm(fs.normal), 1.0, 1e-12);
        EXPECT_NEAR(norm(fs.closest - (x - fs.s * fs.normal)), 0.0, 1e-12);  // the foot point of the extension
        nearest = std::min(nearest, fs.distance);
      }
      EXPECT_NEAR(nearest, -q.s, 1e-12) << shape->name();
    }
    EXPECT_GT(inside, 500) << shape->name();
  }
}

TEST(Faces, ATurnedShapeAnswersAtTheTurnedPoint) {
  const auto plain = make_box({-0.5, -0.4, -0.35}, {0.5, 0.4, 0.35});
  const auto turned = make_rotated(make_box({-0.5, -0.4, -0.35}, {0.5, 0.4, 0.35}), {0.0, 0.0, 1.0}, 90.0, {0.0, 0.0, 0.0});
  // A quarter turn about z maps (x, y, z) to (−y, x, z).
  for (const Vec3 x : {Vec3{0.1, 0.2, 0.3}, Vec3{0.7, -0.1, 0.0}, Vec3{0.0, 0.45, 0.4}}) {
    const SurfacePoint a = plain->query(x), b = turned->query({-x[1], x[0], x[2]});
    EXPECT_NEAR(a.s, b.s, 1e-12);
    EXPECT_NEAR(norm(Vec3{-a.normal[1], a.normal[0], a.normal[2]} - b.normal), 0.0, 1e-12);
    EXPECT_NEAR(norm(Vec3{-a.closest[1], a.closest[0], a.closest[2]} - b.closest), 0.0, 1e-12);
  }
  const BoundingBox bb = turned->bounds();
  EXPECT_NEAR(bb.max[0], 0.4, 1e-12);
  EXPECT_NEAR(bb.max[1], 0.5, 1e-12);
  EXPECT_THROW(make_rotated(make_disc({0.0, 0.0, 0.0}, 1.0), {0.0, 0.0, 1.0}, 10.0, {0.0, 0.0, 0.0}), ParameterError);
}

// The crease patches of a mesh are its faces: the box's 12 triangles make 6 patches that answer
// like the analytic box's faces; a finely tessellated ball is one patch (no faces at all).
TEST(MeshFaces, TheBoxMeshHasTheAnalyticBoxsFacesAndABallHasNone) {
  const Vec3 lo{-0.5, -0.4, -0.35}, hi{0.5, 0.4, 0.35};
  const TriangleMesh mesh = tessellate_box(lo, hi);
  std::vector<int> patch;
  EXPECT_EQ(crease_patches(mesh, 30.0, patch), 6);
  const ExactDistance exact(mesh);
  const MeshFaces faces(mesh, exact, exact, 30.0);
  EXPECT_EQ(faces.face_count(), 6);
  EXPECT_FALSE(faces.face_extensions());
  const auto box = make_box(lo, hi);
  for (int i = 0; i < 500; ++i) {
    const Vec3 x{-0.55 + 1.1 * std::fmod(0.618034 * i, 1.0), -0.45 + 0.9 * std::fmod(0.754878 * i, 1.0),
                 -0.4 + 0.8 * std::fmod(0.569840 * i, 1.0)};
    std::vector<std::pair<int, FaceSample>> mesh_near, box_near;
    faces.faces_near(x, 0.2, mesh_near);
    box->faces_near(x, 0.2, box_near);
    ASSERT_EQ(mesh_near.size(), box_near.size()) << x[0] << " " << x[1] << " " << x[2];
    for (const auto& [f, q] : mesh_near) {
      // The analytic face with the same normal is as far; where x projects onto the face itself
      // (distance = |s|) the foot points agree too (elsewhere the analytic one is on the plane).
      bool matched = false;
      for (const auto& [g, r] : box_near) {
        if (norm(q.normal - r.normal) > 1e-12) continue;
        const bool on_face = r.distance <= std::abs(r.s) + 1e-12;
        matched = std::abs(q.distance - r.distance) < 1e-9 && (!on_face || norm(q.closest - r.closest) < 1e-9);
      }
      EXPECT_TRUE(matched) << "face " << f;
    }
  }
  EXPECT_EQ(crease_patches(tessellate_ball({0.0, 0.0, 0.0}, 0.5, 4), 30.0, patch), 1);
  const TriangleMesh ball = tessellate_ball({0.0, 0.0, 0.0}, 0.5, 3);
  const ExactDistance ball_exact(ball);
  EXPECT_EQ(MeshFaces(ball, ball_exact, ball_exact, 30.0).face_count(), 0);
}

// The project's own CAD-like part (data/meshes/l_bracket.obj: convex and concave edges, turned
// off the axes) with the facets' normals, so u* is the polyhedron's solution: the crease patches
// split the layer, and at h = 1/24 the error is 8× below the single-closest-point layer's
// (measured 7.98e-4 against 8.82e-3).
TEST(MeshFaces, TheBracketConvergesWithThePatchSplitLayer) {
  const std::string file = std::string(NLGEO_SOURCE_DIR) + "/data/meshes/l_bracket.obj";
  const auto split = verify_mesh(file, "face", "consistent", {1.0 / 24, 1.0 / 32});
  const auto unsplit = verify_mesh(file, "face", "consistent-unsplit", {1.0 / 24});
  EXPECT_LT(8.0 * split[0].l2, unsplit[0].l2);
  EXPECT_GE(order(split[0].l2, split[1].l2, 32.0 / 24.0), 1.5) << split[0].l2 << " → " << split[1].l2;
  EXPECT_GT(split[1].by_location.points[2], 0u);
}

/// The largest s along the segment from x to y, sampled at `samples` + 1 points.
double highest_along(const DistanceField& field, const Vec3& x, const Vec3& y, int samples) {
  double top = -1e300;
  for (int k = 0; k <= samples; ++k) top = std::max(top, field.query(x + (static_cast<double>(k) / samples) * (y - x)).s);
  return top;
}

// Line of sight at a concave edge (the bracket's inner corner, where the plane of one arm cuts
// through the other): a pair of points at least h/4 inside (where segments start) is cut exactly
// when the segment between them leaves Ω, against the exact distance sampled along it. Read from tangent planes alone, points
// of one arm beyond the other arm's plane were cut though their segment never left Ω, and on an
// unresolved part the Robin system lost its definiteness.
TEST(LineOfSight, InsidePairsAreCutExactlyWhenTheirSegmentLeavesTheDomain) {
  const TriangleMesh mesh = load_mesh(nlgeo_test::bundled("l_bracket.obj"));
  const ExactDistance exact(mesh);
  Domain dom;
  dom.field = &exact;
  dom.bounds = bounding_box(mesh);
  const double h = 1.0 / 16;
  const System sys = build_system(dom, manufactured_robin_spec(h));
  const ActiveSet& nodes = sys.points.nodes;
  long cut = 0, leave = 0, false_cuts = 0, missed = 0;
  for (std::size_t a = 0; a < nodes.size(); ++a) {
    if (sys.s[a] > -0.25 * h) continue;  // shallower points' segments start a quarter cell deep
    const Coord ca = nodes.coord(a);
    for (const StencilOffset& o : sys.stencil.offsets) {
      const std::int64_t found = nodes.find({ca[0] + o.offset[0], ca[1] + o.offset[1], ca[2] + o.offset[2]});
      if (found <= static_cast<std::int64_t>(a) || sys.s[static_cast<std::size_t>(found)] > -0.25 * h) continue;
      const auto b = static_cast<std::size_t>(found);
      const Vec3 xa = nodes.position(a), xb = nodes.position(b);
      if (norm(xb - xa) <= -sys.s[a] - sys.s[b]) continue;  // the balls about the ends cover it
      const bool is_cut = sys.cut(a, b);
      EXPECT_EQ(is_cut, sys.cut(b, a));
      const double top = highest_along(exact, xa, xb, is_cut ? 1024 : 64);
      cut += is_cut ? 1 : 0;
      leave += top > 0.0 ? 1 : 0;
      false_cuts += is_cut && top <= 0.0 ? 1 : 0;
      missed += !is_cut && top > 0.01 * h ? 1 : 0;
    }
  }
  EXPECT_GT(cut, 10) << "the bracket's inner corner has segments that leave it";
  EXPECT_EQ(false_cuts, 0) << "of " << cut << " cut pairs";
  EXPECT_EQ(missed, 0) << "of " << leave << " pairs whose segment leaves Ω";
}

// A convex shape has no pair out of sight: the test is skipped there (no traces at all), and the
// system is bit for bit the one without line of sight; the torus, which is not convex, is traced.
TEST(LineOfSight, ConvexShapesSkipTheTestAndKeepEveryPair) {
  const double h = 1.0 / 16;
  for (const auto& shape : {make_ball({0.0, 0.0, 0.0}, 0.5), make_box({-0.5, -0.4, -0.35}, {0.5, 0.4, 0.35}),
                            make_rotated(make_cylinder({0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 0.4, 0.4), {1.0, 2.0, 3.0}, 35.0, {})}) {
    SCOPED_TRACE(shape->name());
    ASSERT_TRUE(shape->convex());
    ProblemSpec spec = manufactured_robin_spec(h);
    const System with = build_system(analytic_domain(*shape), spec);
    spec.line_of_sight = false;
    const System without = build_system(analytic_domain(*shape), spec);
    EXPECT_EQ(with.sight_tests, 0);
    EXPECT_TRUE(with.cut_pairs.empty());
    EXPECT_EQ(solve_steady(with).u, solve_steady(without).u);
  }
  const auto torus = make_torus({0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 0.6, 0.3);
  EXPECT_FALSE(torus->convex());
  EXPECT_GT(build_system(analytic_domain(*torus), manufactured_robin_spec(h)).sight_tests, 0);
}

struct EdgeCase {
  const char* shape;
  const char* data;
};

class EdgeStudy : public ::testing::TestWithParam<EdgeCase> {};

// The default treatment at h = 1/16 and 1/32 (δ = ε = 3h): L2 order ≥ 1.5, L∞ order ≥ 0.75 (the
// cylinder's is 0.85 on this pair and 1.18 from 1/16 to 1/64, docs/results.md), the L2 error at 1/32
// within 3× of the ball's at the same h, and at least 8× below the layer that reads one closest
// point per row (measured: 18–40×).
TEST_P(EdgeStudy, ConvergesAtSecondOrderWithTheFaceSplitLayer) {
  const EdgeCase c = GetParam();
  const std::vector<double> hs{1.0 / 16, 1.0 / 32};
  const auto split = verify_3d(c.shape, c.data, "consistent", hs);
  const auto unsplit = verify_3d(c.shape, c.data, "consistent-unsplit", {1.0 / 32});
  const auto ball = verify_3d("ball", c.data, "consistent", {1.0 / 32});
  EXPECT_GE(order(split[0].l2, split[1].l2, 2.0), 1.5) << c.shape << " L2 " << split[0].l2 << " → " << split[1].l2;
  EXPECT_GE(order(split[0].linf, split[1].linf, 2.0), 0.75) << c.shape << " Linf " << split[0].linf << " → " << split[1].linf;
  EXPECT_LT(split[1].l2, 3.0 * ball[0].l2) << c.shape << " vs the ball's " << ball[0].l2;
  EXPECT_LT(8.0 * split[1].l2, unsplit[0].l2) << c.shape;
  // The error is measured where it lives; the shapes have edges and corners (a cylinder no corner).
  EXPECT_GT(split[1].by_location.points[2], 0u);
  double shares = 0.0;
  for (double s : split[1].by_location.share) shares += std::max(s, 0.0);
  EXPECT_NEAR(shares, 1.0, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Shapes, EdgeStudy,
                         ::testing::Values(EdgeCase{"box", "robin"}, EdgeCase{"box", "neumann"}, EdgeCase{"cylinder", "robin"},
                                           EdgeCase{"box-turned", "robin"}, EdgeCase{"cylinder-turned", "neumann"}),
                         [](const auto& param_info) {
                           std::string name = std::string(param_info.param.shape) + "_" + param_info.param.data;
                           for (char& ch : name)
                             if (ch == '-') ch = '_';
                           return name;
                         });

System box_system(int threads, double h) {
  const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
  static const auto shape = verification_shape("box-turned");
  return build_system(analytic_domain(*shape), manufactured_robin_spec(h));
}

// The split keeps what the layer promised: the layer sums to the surface area (to the O(h) of the
// edges: measured +0.3% at h = 1/32, +0.15% at 1/64), the flux balance is exact, and the face
// terms and the solution do not depend on the thread count.
TEST(FaceSplit, LayerSumsToTheAreaBalanceIsExactAndThreadsDoNotMatter) {
  const double h = 1.0 / 20;
  const System one = box_system(1, h), two = box_system(2, h);
  const auto shape = verification_shape("box-turned");
  EXPECT_GT(one.face_terms.size(), 0u);
  EXPECT_NEAR(one.layer_sum / shape->boundary_measure(), 1.0, 0.01);
  ASSERT_EQ(one.face_terms.size(), two.face_terms.size());
  for (std::size_t k = 0; k < one.face_terms.size(); ++k) EXPECT_EQ(one.face_terms[k].layer, two.face_terms[k].layer);
  Solution a, b;
  {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    a = solve_steady(one);
  }
  {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    b = solve_steady(two);
  }
  EXPECT_EQ(a.u, b.u);
  const Diagnostics dg = diagnose(one, a.u, 0.0);
  double scale = std::abs(dg.source_total);
  for (double f : dg.region_flux) scale += std::abs(f);
  EXPECT_LT(std::abs(dg.balance), 1e-8 * (scale + one.layer_sum));  // the solver tolerance, against the flux scale
}

// κ = 1 + c (x > 0.1) on the ball, Robin cooling (α = 1, u∞ = 0), h = 1/24. Before the layer
// weighed missing and scaled neighbours by κ, CG diverged for c ≥ 1e3 (relative residual 14 618
// after 28 iterations at 1e3). The layer is now bounded whatever the contrast, so the Robin
// diagonal stays as small against the operator as on a uniform part and CG converges.
TEST(KappaContrast, TheDefaultSystemStaysDefiniteUpToAMillion) {
  const auto ball = make_ball({0.0, 0.0, 0.0}, 0.5);
  double uniform_min = 0.0;
  for (const double c : {0.0, 1e3, 1e6}) {
    ProblemSpec spec;
    spec.spacing = 1.0 / 24;
    spec.horizon = 3.0 / 24;
    if (c > 0.0) spec.kappa = [c](const Vec3& x) { return 1.0 + c * (x[0] > 0.1 ? 1.0 : 0.0); };
    spec.source = [](const Vec3&, double) { return 1.0; };
    BoundaryCondition bc;
    bc.kind = BoundaryKind::robin;
    bc.alpha = 1.0;
    bc.ambient = [](const Vec3&, const Vec3&, double) { return 0.0; };
    spec.boundary = {bc};
    const System sys = build_system(analytic_domain(*ball), spec);
    double lowest = 0.0;
    for (double z : sys.layer) lowest = std::min(lowest, z);
    if (c == 0.0) uniform_min = lowest;
    // As bounded as on the uniform part (measured −1.57 uniform, −2.20 at both contrasts).
    EXPECT_GT(lowest, 2.0 * uniform_min) << "c = " << c;
    const Solution sol = solve_steady(sys);
    EXPECT_TRUE(sol.report.converged) << "c = " << c;
    EXPECT_LT(sol.report.iterations, 300) << "c = " << c;
    for (double u : sol.u) ASSERT_TRUE(std::isfinite(u));
    // Heat balance: the unit source leaves through the surface.
    const Diagnostics dg = diagnose(sys, sol.u, 0.0);
    EXPECT_NEAR(dg.balance / dg.source_total, 0.0, 1e-6) << "c = " << c;
  }
}

}  // namespace
}  // namespace nlgeo
