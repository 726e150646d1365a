// Discrete curvature: analytic oracles (ball, torus), the exact discrete Gauss–Bonnet identity,
// scaling laws, degenerate and non-manifold input, and the boundary-layer Jacobian.
//
// Meshes used, by property:
//   icosphere(level, R)      closed, genus 0 (χ = 2), vertices on the sphere, near-uniform,
//                            valence 6 except 12 valence-5 vertices
//   torus_grid(nu, nv, R, r) closed, genus 1 (χ = 0), vertices on the torus, regular valence-6 grid
//   open cap of an icosphere open, boundary loop
//   two touching icospheres  non-manifold vertex (two fans meeting at a point)
//   icosphere with a fin     non-manifold edge (used by three triangles)
//   icosphere with a sliver  closed, one zero-area triangle with a vertex on its long edge

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <utility>
#include <vector>

#include <nlgeo/geometry/curvature.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>

namespace nlgeo {
namespace {

constexpr double kPi = std::numbers::pi;

std::size_t idx(int i) { return static_cast<std::size_t>(i); }

TriangleMesh with_single_region(TriangleMesh mesh) {
  mesh.triangle_region.assign(mesh.triangles.size(), 0);
  mesh.region_names = {"surface"};
  return mesh;
}

// Icosahedron subdivided `level` times (each triangle into four at its edge midpoints), every
// vertex projected onto the sphere of radius `radius` about the origin. Outward oriented.
TriangleMesh icosphere(int level, double radius) {
  const double p = (1.0 + std::sqrt(5.0)) / 2.0;
  TriangleMesh m;
  m.vertices = {{-1, p, 0},  {1, p, 0},  {-1, -p, 0}, {1, -p, 0}, {0, -1, p},  {0, 1, p},
                {0, -1, -p}, {0, 1, -p}, {p, 0, -1},  {p, 0, 1},  {-p, 0, -1}, {-p, 0, 1}};
  m.triangles = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                 {3, 9, 4},  {3, 4, 2}, {3, 2, 6}, {3, 6, 8},  {3, 8, 9},   {4, 9, 5}, {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& v : m.vertices) v = radius * normalized(v);
  for (int l = 0; l < level; ++l) {
    std::map<std::pair<int, int>, int> midpoint_of;
    auto midpoint = [&](int a, int b) {
      const std::pair<int, int> key{std::min(a, b), std::max(a, b)};
      if (auto it = midpoint_of.find(key); it != midpoint_of.end()) return it->second;
      const int id = static_cast<int>(m.vertices.size());
      m.vertices.push_back(radius * normalized(0.5 * (m.vertices[idx(a)] + m.vertices[idx(b)])));
      midpoint_of.emplace(key, id);
      return id;
    };
    std::vector<std::array<int, 3>> finer;
    for (const auto& t : m.triangles) {
      const int ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]), ca = midpoint(t[2], t[0]);
      finer.push_back({t[0], ab, ca});
      finer.push_back({t[1], bc, ab});
      finer.push_back({t[2], ca, bc});
      finer.push_back({ab, bc, ca});
    }
    m.triangles = std::move(finer);
  }
  return with_single_region(std::move(m));
}

// Torus about the z axis, tube centre radius R, tube radius r: vertex (i, j) sits at
// φ = 2π i/nu around the axis and θ = 2π j/nv around the tube (θ = 0 outer equator, θ = π inner
// equator when nv is even). Each grid quad is split along the same diagonal. Outward oriented.
TriangleMesh torus_grid(int nu, int nv, double R, double r) {
  TriangleMesh m;
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      const double phi = 2.0 * kPi * i / nu, theta = 2.0 * kPi * j / nv;
      const double rho = R + r * std::cos(theta);
      m.vertices.push_back({rho * std::cos(phi), rho * std::sin(phi), r * std::sin(theta)});
    }
  }
  auto id = [&](int i, int j) { return (i % nu) * nv + (j % nv); };
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return with_single_region(std::move(m));
}

double torus_theta(int vertex, int nv) { return 2.0 * kPi * (vertex % nv) / nv; }
double torus_gaussian(double theta, double R, double r) { return std::cos(theta) / (r * (R + r * std::cos(theta))); }
double torus_mean(double theta, double R, double r) { return 0.5 * (1.0 / r + std::cos(theta) / (R + r * std::cos(theta))); }

double longest_edge(const TriangleMesh& mesh) {
  double h = 0.0;
  for (const auto& t : mesh.triangles) {
    for (int c = 0; c < 3; ++c) {
      h = std::max(h, norm(mesh.vertices[idx(t[idx(c)])] - mesh.vertices[idx(t[idx((c + 1) % 3)])]));
    }
  }
  return h;
}

double total_angle_defect(const VertexCurvature& c) {
  double sum = 0.0;
  for (std::size_t v = 0; v < c.gaussian.size(); ++v) sum += c.gaussian[v] * c.mixed_area[v];
  return sum;
}

double total_absolute_defect(const VertexCurvature& c) {
  double sum = 0.0;
  for (std::size_t v = 0; v < c.gaussian.size(); ++v) sum += std::abs(c.gaussian[v] * c.mixed_area[v]);
  return sum;
}

bool all_values_finite(const VertexCurvature& c) {
  for (std::size_t v = 0; v < c.mean.size(); ++v) {
    if (!std::isfinite(c.mean[v]) || !std::isfinite(c.gaussian[v]) || !std::isfinite(c.mixed_area[v])) {
      return false;
    }
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// (1) Ball: convergence to H = 1/R, K = 1/R² with observed order.

// Measured (R = 2, max over all vertices of the relative error, h = longest edge):
//   level  V      h        |H − 1/R|·R   |K − 1/R²|·R²
//   3      642    0.3293   3.48e-5       5.50e-3
//   4      2562   0.1652   8.71e-6       1.41e-3
//   5      10242  0.0827   2.18e-6       3.55e-4
// observed orders 2.01, 2.00 (H) and 1.97, 1.99 (K); levels 5→6 continue at 2.00 / 2.00.
// Why second order and not the first order these estimators have on general meshes: both are only
// O(h) (or not convergent at all, for the pointwise cotangent H) on irregular meshes, and gain
// O(h²) through symmetric cancellation on 1-rings close to regular hexagons (Xu 2004 for the
// cotangent Laplacian; Borrelli, Cazals & Morvan 2003 for the angle defect). Midpoint-subdivided
// icospheres have such 1-rings at every valence-6 vertex; at the 12 valence-5 vertices the 1-ring
// is a regular pentagon, where H comes out exact to rounding (measured 1e-14) and K converges at
// O(h²) too (1.7e-2, 4.2e-3, 1.1e-3, 2.6e-4 for levels 2–5). The maximum error therefore sits at
// valence-6 vertices. Levels 0–1 are excluded: there H is exact to rounding by the icosahedral
// symmetry, which would make the first ratio meaningless. The band [1.8, 2.3] fails a degraded
// estimator (checked by mutation: barycentric instead of mixed areas stalls at 15 % error, order
// 0; swapped cotangent weights also fail) and allows the small pre-asymptotic drift seen above.
TEST(VertexCurvature, ConvergesToBallCurvatureAtSecondOrderOnIcospheres) {
  const double R = 2.0;
  std::vector<double> h, error_mean, error_gaussian;
  for (int level = 3; level <= 5; ++level) {
    const TriangleMesh mesh = icosphere(level, R);
    const VertexCurvature c = vertex_curvatures(mesh);
    double em = 0.0, eg = 0.0;
    for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
      em = std::max(em, std::abs(c.mean[v] * R - 1.0));
      eg = std::max(eg, std::abs(c.gaussian[v] * R * R - 1.0));
    }
    h.push_back(longest_edge(mesh));
    error_mean.push_back(em);
    error_gaussian.push_back(eg);
    std::printf("icosphere level %d: V = %zu, h = %.4f, max rel error H = %.3e, K = %.3e\n", level, mesh.vertices.size(), h.back(), em, eg);
  }
  // Loose absolute ceilings at the finest level, so a constant offset cannot pass on its order.
  EXPECT_LT(error_mean.back(), 1e-5);
  EXPECT_LT(error_gaussian.back(), 1e-3);
  for (std::size_t k = 1; k < h.size(); ++k) {
    const double order_mean = std::log(error_mean[k - 1] / error_mean[k]) / std::log(h[k - 1] / h[k]);
    const double order_gaussian = std::log(error_gaussian[k - 1] / error_gaussian[k]) / std::log(h[k - 1] / h[k]);
    std::printf("observed order, levels %zu->%zu: H %.3f, K %.3f\n", k + 2, k + 3, order_mean, order_gaussian);
    EXPECT_GE(order_mean, 1.8);
    EXPECT_LE(order_mean, 2.3);
    EXPECT_GE(order_gaussian, 1.8);
    EXPECT_LE(order_gaussian, 2.3);
  }
}

TEST(VertexCurvature, IsPositiveOnConvexAndFlipsMeanOnlyWhenOrientationFlips) {
  TriangleMesh mesh = icosphere(2, 1.0);
  const VertexCurvature outward = vertex_curvatures(mesh);
  for (auto& t : mesh.triangles) std::swap(t[1], t[2]);
  const VertexCurvature inward = vertex_curvatures(mesh);
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    EXPECT_GT(outward.mean[v], 0.0);
    EXPECT_GT(outward.gaussian[v], 0.0);
    EXPECT_NEAR(inward.mean[v], -outward.mean[v], 1e-12);
    EXPECT_NEAR(inward.gaussian[v], outward.gaussian[v], 1e-12);
  }
}

// ---------------------------------------------------------------------------------------------
// (2) Discrete Gauss–Bonnet: Σ_i K_i A_i = Σ_i (2π − Σθ) = 2πV − πF = 2πχ holds exactly for the
// angle-defect estimator, so only rounding separates the two sides. The tolerance is relative to
// the total absolute defect (χ = 0 for the torus has no scale of its own).

void expect_gauss_bonnet(const TriangleMesh& mesh, int euler_characteristic) {
  const VertexCurvature c = vertex_curvatures(mesh);
  const double total = total_angle_defect(c);
  const double scale = std::max(2.0 * kPi, total_absolute_defect(c));
  EXPECT_NEAR(total, 2.0 * kPi * euler_characteristic, 1e-10 * scale)
      << "V = " << mesh.vertices.size() << ", F = " << mesh.triangles.size();
}

TEST(VertexCurvature, SatisfiesDiscreteGaussBonnetOnClosedSphere) {
  expect_gauss_bonnet(icosphere(0, 1.0), 2);
  expect_gauss_bonnet(icosphere(3, 1.0), 2);
  expect_gauss_bonnet(icosphere(5, 3.0), 2);
}

TEST(VertexCurvature, SatisfiesDiscreteGaussBonnetOnClosedTorus) {
  expect_gauss_bonnet(torus_grid(64, 16, 1.0, 0.25), 0);
  expect_gauss_bonnet(torus_grid(256, 64, 1.0, 0.25), 0);
  // Coarse and strongly distorted: the identity does not care about mesh quality.
  expect_gauss_bonnet(torus_grid(7, 5, 1.0, 0.6), 0);
}

// The mixed areas tile the surface (Voronoi cells of non-obtuse triangles, ½/¼/¼ of obtuse ones).
TEST(VertexCurvature, MixedAreasPartitionTheSurface) {
  for (const TriangleMesh& mesh : {icosphere(3, 2.0), torus_grid(7, 5, 1.0, 0.6), torus_grid(64, 16, 1.0, 0.25)}) {
    const VertexCurvature c = vertex_curvatures(mesh);
    double sum = 0.0;
    for (double a : c.mixed_area) {
      EXPECT_GT(a, 0.0);
      sum += a;
    }
    EXPECT_NEAR(sum, surface_area(mesh), 1e-12 * surface_area(mesh));
  }
}

// ---------------------------------------------------------------------------------------------
// (3) Torus R = 1, r = 0.25: K = cos θ / (r (R + r cos θ)), H = ½ (1/r + cos θ / (R + r cos θ)).

// Measured on a 4nv × nv grid, max over all vertices of |H − H_exact|/H_exact and
// |K − K_exact| / max|K_exact| (K changes sign, so a pointwise relative error is meaningless):
//   nv = 16: H 7.2e-3, K 8.1e-3;  nv = 32: H 1.8e-3, K 2.0e-3;  nv = 64: H 4.6e-4, K 5.1e-4.
// At nv = 32: outer equator K = 3.2055 (exact 3.2), inner K = −5.3224 (exact −5.3333),
// outer H = 2.3991 (2.4), inner H = 1.3358 (1.3333).
TEST(VertexCurvature, MatchesTorusCurvatureWithSaddleInside) {
  const double R = 1.0, r = 0.25;
  const int nv = 32, nu = 4 * nv;
  const TriangleMesh mesh = torus_grid(nu, nv, R, r);
  const VertexCurvature c = vertex_curvatures(mesh);
  const double max_abs_gaussian = 1.0 / (r * (R - r));

  const int outer = 0, inner = nv / 2;  // vertex (0, 0) and (0, nv/2)
  EXPECT_GT(c.gaussian[idx(outer)], 0.0);
  EXPECT_LT(c.gaussian[idx(inner)], 0.0);
  EXPECT_NEAR(c.gaussian[idx(outer)], 1.0 / (r * (R + r)), 0.01 * max_abs_gaussian);
  EXPECT_NEAR(c.gaussian[idx(inner)], -1.0 / (r * (R - r)), 0.01 * max_abs_gaussian);

  double error_mean = 0.0, error_gaussian = 0.0;
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    const double theta = torus_theta(static_cast<int>(v), nv);
    error_mean = std::max(error_mean, std::abs(c.mean[v] - torus_mean(theta, R, r)) / torus_mean(theta, R, r));
    error_gaussian = std::max(error_gaussian, std::abs(c.gaussian[v] - torus_gaussian(theta, R, r)) / max_abs_gaussian);
  }
  std::printf("torus %d x %d: max rel error H = %.3e, K = %.3e\n", nu, nv, error_mean, error_gaussian);
  EXPECT_LT(error_mean, 5e-3);
  EXPECT_LT(error_gaussian, 5e-3);

  // Doubling the resolution divides the errors by about four (second order, as on the sphere).
  const TriangleMesh finer = torus_grid(2 * nu, 2 * nv, R, r);
  const VertexCurvature cf = vertex_curvatures(finer);
  double finer_mean = 0.0, finer_gaussian = 0.0;
  for (std::size_t v = 0; v < finer.vertices.size(); ++v) {
    const double theta = torus_theta(static_cast<int>(v), 2 * nv);
    finer_mean = std::max(finer_mean, std::abs(cf.mean[v] - torus_mean(theta, R, r)) / torus_mean(theta, R, r));
    finer_gaussian = std::max(finer_gaussian, std::abs(cf.gaussian[v] - torus_gaussian(theta, R, r)) / max_abs_gaussian);
  }
  const double order_mean = std::log2(error_mean / finer_mean);
  const double order_gaussian = std::log2(error_gaussian / finer_gaussian);
  std::printf("torus observed order: H %.3f, K %.3f\n", order_mean, order_gaussian);
  EXPECT_GE(order_mean, 1.8);
  EXPECT_GE(order_gaussian, 1.8);
}

// ---------------------------------------------------------------------------------------------
// (4) Boundary-layer Jacobian.

TEST(LayerJacobian, IsSquaredRadiusRatioForBall) {
  const double R = 2.0, H = 1.0 / R, K = 1.0 / (R * R);
  for (double r : {0.0, 0.1, 0.5, 1.0, 1.5, 1.9}) {
    const double expected = (1.0 - r / R) * (1.0 - r / R);
    EXPECT_NEAR(layer_jacobian(H, K, -r), 1.0 - 2.0 * r / R + r * r / (R * R), 1e-14);
    EXPECT_NEAR(layer_jacobian(H, K, -r), expected, 1e-14) << "r = " << r;
  }
  // Outside the ball the shell grows: (1 + s/R)².
  for (double s : {0.1, 1.0, 3.0}) EXPECT_NEAR(layer_jacobian(H, K, s), (1.0 + s / R) * (1.0 + s / R), 1e-14);
  // Flat surface: no correction.
  EXPECT_EQ(layer_jacobian(0.0, 0.0, -0.7), 1.0);
}

TEST(LayerJacobian, IsClampedToSmallPositiveMinimumNearFocalSurface) {
  const double R = 2.0, H = 1.0 / R, K = 1.0 / (R * R);
  EXPECT_EQ(layer_jacobian(H, K, -R), kMinLayerJacobian);                 // the centre: exactly 0
  EXPECT_EQ(layer_jacobian(H, K, -R * (1.0 - 1e-3)), kMinLayerJacobian);  // 1e-6 before clamping
  EXPECT_GT(layer_jacobian(H, K, -R * (1.0 - 0.1)), kMinLayerJacobian);   // 0.01: untouched
  EXPECT_NEAR(layer_jacobian(H, K, -R * (1.0 - 0.1)), 0.01, 1e-14);
  // Saddle (K < 0): 1 + K s² turns negative for |s| > 1, never returned as such.
  EXPECT_EQ(layer_jacobian(0.0, -1.0, 2.0), kMinLayerJacobian);
  EXPECT_EQ(layer_jacobian(0.0, -1.0, -2.0), kMinLayerJacobian);
  EXPECT_TRUE(std::isnan(layer_jacobian(std::nan(""), 1.0, 0.5)));
}

// End to end: curvature interpolated at closest points of a fine icosphere gives the ball's |J|.
TEST(LayerJacobian, MatchesBallFromInterpolatedMeshCurvature) {
  const double R = 2.0;
  const TriangleMesh mesh = icosphere(4, R);
  const VertexCurvature c = vertex_curvatures(mesh);
  for (int t = 0; t < static_cast<int>(mesh.triangles.size()); t += 97) {
    const auto& tri = mesh.triangles[idx(t)];
    const Vec3 p = 0.2 * mesh.vertices[idx(tri[0])] + 0.3 * mesh.vertices[idx(tri[1])] + 0.5 * mesh.vertices[idx(tri[2])];
    const CurvatureAt k = curvature_at(mesh, c, t, p);
    for (double r : {0.1, 0.5, 1.0}) {
      EXPECT_NEAR(layer_jacobian(k.mean, k.gaussian, -r), (1.0 - r / R) * (1.0 - r / R), 1e-3) << "triangle " << t << ", r = " << r;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// curvature_at

TEST(CurvatureAt, ReproducesLinearVertexDataOnTheTriangle) {
  TriangleMesh mesh = with_single_region(TriangleMesh{{{0, 0, 0}, {2, 0, 0}, {0, 1, 0}}, {{0, 1, 2}}, {}, {}});
  // A linear field f(x, y) = 1 + 2x + 3y stored at the vertices is reproduced exactly.
  auto f = [](const Vec3& x) { return 1.0 + 2.0 * x[0] + 3.0 * x[1]; };
  VertexCurvature c;
  for (const Vec3& v : mesh.vertices) {
    c.mean.push_back(f(v));
    c.gaussian.push_back(-f(v));
    c.mixed_area.push_back(1.0);
  }
  for (const Vec3& p : {Vec3{0, 0, 0}, Vec3{2, 0, 0}, Vec3{0.5, 0.25, 0}, Vec3{1.0, 0.5, 0}}) {
    const CurvatureAt k = curvature_at(mesh, c, 0, p);
    EXPECT_NEAR(k.mean, f(p), 1e-14);
    EXPECT_NEAR(k.gaussian, -f(p), 1e-14);
  }
  // Off the plane: projected onto the triangle.
  EXPECT_NEAR(curvature_at(mesh, c, 0, Vec3{0.5, 0.25, 3.0}).mean, f({0.5, 0.25, 0}), 1e-14);
  // Outside the triangle: clamped to the closest point, (1, 0.5) on the hypotenuse; never extrapolated.
  EXPECT_NEAR(curvature_at(mesh, c, 0, Vec3{1.2, 0.9, 0.0}).mean, f({1.0, 0.5, 0.0}), 1e-14);
  EXPECT_NEAR(curvature_at(mesh, c, 0, Vec3{-5.0, -5.0, 0.0}).mean, f({0, 0, 0}), 1e-14);
}

TEST(CurvatureAt, AveragesVertexValuesOnZeroAreaTriangle) {
  TriangleMesh mesh = with_single_region(TriangleMesh{{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, {{0, 1, 2}}, {}, {}});
  const VertexCurvature c{{1.0, 2.0, 6.0}, {3.0, 0.0, 0.0}, {0.0, 0.0, 0.0}};
  const CurvatureAt k = curvature_at(mesh, c, 0, Vec3{0.3, 0.0, 0.0});
  EXPECT_DOUBLE_EQ(k.mean, 3.0);
  EXPECT_DOUBLE_EQ(k.gaussian, 1.0);
}

TEST(CurvatureAt, ThrowsOnBadTriangleMismatchedCurvatureOrNonFinitePoint) {
  const TriangleMesh mesh = icosphere(1, 1.0);
  const VertexCurvature c = vertex_curvatures(mesh);
  EXPECT_THROW(curvature_at(mesh, c, -1, Vec3{0, 0, 1}), ParameterError);
  EXPECT_THROW(curvature_at(mesh, c, static_cast<int>(mesh.triangles.size()), Vec3{0, 0, 1}), ParameterError);
  EXPECT_THROW(curvature_at(mesh, vertex_curvatures(icosphere(0, 1.0)), 0, Vec3{0, 0, 1}), ParameterError);
  EXPECT_THROW(curvature_at(mesh, c, 0, Vec3{std::nan(""), 0, 1}), ParameterError);
  EXPECT_NO_THROW(curvature_at(mesh, c, 0, Vec3{0, 0, 1}));
}

// ---------------------------------------------------------------------------------------------
// (5) Degenerate, open and non-manifold input.

// A closed sphere with one triangle split at the midpoint m of an edge (a, b), closed again by the
// zero-area sliver (a, b, m): m lies on the sliver's long edge, where the sliver's corner angle is
// π. Keeping the sliver's angles leaves m flat (defect ≈ 0) and Gauss–Bonnet exact; dropping them
// would report a defect of π at m.
TriangleMesh sphere_with_sliver() {
  TriangleMesh mesh = icosphere(2, 1.0);
  const auto tri = mesh.triangles[0];
  const int a = tri[0], b = tri[1], c = tri[2];
  const int m = static_cast<int>(mesh.vertices.size());
  mesh.vertices.push_back(0.5 * (mesh.vertices[idx(a)] + mesh.vertices[idx(b)]));
  mesh.triangles[0] = {a, m, c};
  mesh.triangles.push_back({m, b, c});
  mesh.triangles.push_back({a, b, m});  // the sliver, consistently oriented with its neighbour (b, a, ·)
  return with_single_region(std::move(mesh));
}

TEST(VertexCurvature, SliverTriangleGivesFiniteValuesAndKeepsGaussBonnet) {
  const TriangleMesh mesh = sphere_with_sliver();
  const VertexCurvature c = vertex_curvatures(mesh);
  EXPECT_TRUE(all_values_finite(c));
  const std::size_t m = mesh.vertices.size() - 1;
  ASSERT_GT(c.mixed_area[m], 0.0);
  EXPECT_NEAR(c.gaussian[m] * c.mixed_area[m], 0.0, 1e-12);  // would be π without the sliver's angles
  expect_gauss_bonnet(mesh, 2);
  // Vertices away from the modified triangle are untouched. (Its own corners a, b, c are not: the
  // sliver's edges carry no cotangent weight, so H there is finite but inaccurate, e.g. 1.21 at a
  // and −4.25 at m instead of 1.)
  const TriangleMesh original = icosphere(2, 1.0);
  const VertexCurvature reference = vertex_curvatures(original);
  const auto t0 = original.triangles[0];
  for (std::size_t v = 0; v < reference.mean.size(); ++v) {
    if (static_cast<int>(v) == t0[0] || static_cast<int>(v) == t0[1] || static_cast<int>(v) == t0[2]) continue;
    EXPECT_NEAR(c.mean[v], reference.mean[v], 1e-12);
  }
}

// The same construction in a flat 4 × 4 grid with coordinates exact in binary, so the sliver's
// area is exactly 0 (its cotangents would be ±inf): the interior of the grid stays flat.
TEST(VertexCurvature, ExactlyCollinearSliverIsSkippedWithoutNaN) {
  TriangleMesh mesh;
  const int n = 5;  // vertices per side
  auto id = [&](int i, int j) { return j * n + i; };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) mesh.vertices.push_back({static_cast<double>(i), static_cast<double>(j), 0.0});
  }
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      mesh.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      mesh.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  // Triangle (a, b, c) = ((1,1), (2,1), (2,2)) is split at m = (1.5, 1); its neighbour below keeps
  // the edge (b, a), and the sliver (a, b, m) closes the gap.
  const int a = id(1, 1), b = id(2, 1), c = id(2, 2);
  const int m = static_cast<int>(mesh.vertices.size());
  mesh.vertices.push_back({1.5, 1.0, 0.0});
  auto split = std::find(mesh.triangles.begin(), mesh.triangles.end(), std::array<int, 3>{a, b, c});
  ASSERT_NE(split, mesh.triangles.end());
  *split = {a, m, c};
  mesh.triangles.push_back({m, b, c});
  mesh.triangles.push_back({a, b, m});
  ASSERT_EQ(triangle_area(mesh, static_cast<int>(mesh.triangles.size()) - 1), 0.0);
  mesh = with_single_region(std::move(mesh));

  const VertexCurvature curvature = vertex_curvatures(mesh);
  EXPECT_TRUE(all_values_finite(curvature));
  for (int j = 1; j + 1 < n; ++j) {
    for (int i = 1; i + 1 < n; ++i) {
      EXPECT_NEAR(curvature.gaussian[idx(id(i, j))], 0.0, 1e-12) << "vertex (" << i << ", " << j << ")";
      // Linear precision of the cotangent Laplacian: 0 wherever the whole fan carries weights.
      if (id(i, j) != a && id(i, j) != b) {
        EXPECT_NEAR(curvature.mean[idx(id(i, j))], 0.0, 1e-12);
      }
    }
  }
  ASSERT_GT(curvature.mixed_area[idx(m)], 0.0);
  EXPECT_NEAR(curvature.gaussian[idx(m)], 0.0, 1e-12);  // π / A_m if the sliver's angles were dropped
  EXPECT_EQ(curvature.gaussian[0], 0.0);                // a boundary corner
}

TEST(VertexCurvature, RepeatedIndexTriangleIsIgnored) {
  TriangleMesh mesh = icosphere(2, 1.0);
  const VertexCurvature reference = vertex_curvatures(mesh);
  mesh.triangles.push_back({5, 5, 7});
  mesh.triangles.push_back({3, 3, 3});
  mesh = with_single_region(std::move(mesh));
  const VertexCurvature c = vertex_curvatures(mesh);
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    EXPECT_EQ(c.mean[v], reference.mean[v]);
    EXPECT_EQ(c.gaussian[v], reference.gaussian[v]);
  }
}

// Edge split at a point coinciding with one endpoint: two triangles with a zero-length edge inside
// an otherwise closed manifold mesh. Their angles are undefined, so the values near them are not
// meaningful, but they must stay finite.
TEST(VertexCurvature, CollapsedEdgeTrianglesGiveFiniteValues) {
  TriangleMesh mesh = icosphere(2, 1.0);
  const auto t0 = mesh.triangles[0];
  const int a = t0[0], b = t0[1], c = t0[2];
  // The neighbour across (a, b) is the triangle holding the directed edge b → a.
  std::size_t neighbour = 0;
  int d = -1;
  for (std::size_t t = 1; t < mesh.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      if (mesh.triangles[t][idx(k)] == b && mesh.triangles[t][idx((k + 1) % 3)] == a) {
        neighbour = t;
        d = mesh.triangles[t][idx((k + 2) % 3)];
      }
    }
  }
  ASSERT_GE(d, 0);
  const int m = static_cast<int>(mesh.vertices.size());
  mesh.vertices.push_back(mesh.vertices[idx(a)]);  // same position as a, new index
  mesh.triangles[0] = {a, m, c};
  mesh.triangles.push_back({m, b, c});
  mesh.triangles[neighbour] = {b, m, d};
  mesh.triangles.push_back({m, a, d});
  mesh = with_single_region(std::move(mesh));
  const VertexCurvature curvature = vertex_curvatures(mesh);
  EXPECT_TRUE(all_values_finite(curvature));
  // A lone zero-length-edge triangle and a collinear one: finite, all boundary, so zero.
  const TriangleMesh lone = with_single_region(TriangleMesh{{{0, 0, 0}, {0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, {{0, 1, 2}, {1, 2, 3}}, {}, {}});
  const VertexCurvature lc = vertex_curvatures(lone);
  EXPECT_TRUE(all_values_finite(lc));
  for (std::size_t v = 0; v < lone.vertices.size(); ++v) {
    EXPECT_EQ(lc.mean[v], 0.0);
    EXPECT_EQ(lc.gaussian[v], 0.0);
  }
}

// An open cap (the triangles of an icosphere with centroid above z = 0.3): boundary vertices get
// 0; interior vertices, whose whole 1-ring survived, get exactly the closed sphere's values.
TEST(VertexCurvature, IsZeroOnOpenBoundaryAndUnchangedInside) {
  const TriangleMesh sphere = icosphere(3, 1.0);
  const VertexCurvature reference = vertex_curvatures(sphere);
  TriangleMesh cap;
  cap.vertices = sphere.vertices;
  std::vector<int> kept_corners(sphere.vertices.size(), 0), all_corners(sphere.vertices.size(), 0);
  for (const auto& t : sphere.triangles) {
    const double z = (sphere.vertices[idx(t[0])][2] + sphere.vertices[idx(t[1])][2] + sphere.vertices[idx(t[2])][2]) / 3.0;
    for (int v : t) ++all_corners[idx(v)];
    if (z > 0.3) {
      cap.triangles.push_back(t);
      for (int v : t) ++kept_corners[idx(v)];
    }
  }
  cap = with_single_region(std::move(cap));
  const VertexCurvature c = vertex_curvatures(cap);
  EXPECT_TRUE(all_values_finite(c));
  int interior = 0, boundary = 0;
  for (std::size_t v = 0; v < cap.vertices.size(); ++v) {
    if (kept_corners[v] == 0) {
      EXPECT_EQ(c.mean[v], 0.0);  // unused vertex
      EXPECT_EQ(c.mixed_area[v], 0.0);
    } else if (kept_corners[v] == all_corners[v]) {
      ++interior;
      EXPECT_NEAR(c.mean[v], reference.mean[v], 1e-12);
      EXPECT_NEAR(c.gaussian[v], reference.gaussian[v], 1e-12);
    } else {
      ++boundary;
      EXPECT_EQ(c.mean[v], 0.0);
      EXPECT_EQ(c.gaussian[v], 0.0);
    }
  }
  EXPECT_GT(interior, 10);
  EXPECT_GT(boundary, 10);
}

// Two unit spheres touching at one shared vertex: that vertex has two separate fans.
TEST(VertexCurvature, IsZeroAtNonManifoldVertexWhereTwoSurfacesTouch) {
  const TriangleMesh a = icosphere(2, 1.0);
  const VertexCurvature reference = vertex_curvatures(a);
  TriangleMesh both = a;
  const Vec3 contact = a.vertices[0];
  const int offset = static_cast<int>(a.vertices.size());
  // Second sphere: point reflection through the contact point (orientation reversing, so the
  // windings are flipped back to outward); its vertex 0 lands on the contact point and is merged.
  for (const Vec3& v : a.vertices) both.vertices.push_back(2.0 * contact - v);
  auto remap = [&](int v) { return v == 0 ? 0 : v + offset; };
  for (const auto& t : a.triangles) both.triangles.push_back({remap(t[0]), remap(t[2]), remap(t[1])});
  both = with_single_region(std::move(both));
  const VertexCurvature c = vertex_curvatures(both);
  EXPECT_TRUE(all_values_finite(c));
  EXPECT_EQ(c.mean[0], 0.0);
  EXPECT_EQ(c.gaussian[0], 0.0);
  for (std::size_t v = 1; v < a.vertices.size(); ++v) {
    EXPECT_NEAR(c.mean[v], reference.mean[v], 1e-12);
    EXPECT_NEAR(c.mean[v + idx(offset)], reference.mean[v], 1e-9);
    EXPECT_NEAR(c.gaussian[v + idx(offset)], reference.gaussian[v], 1e-9);
  }
}

// A fin: a third triangle on an edge of a closed sphere makes that edge non-manifold.
TEST(VertexCurvature, IsZeroAtNonManifoldEdge) {
  TriangleMesh mesh = icosphere(2, 1.0);
  const int a = mesh.triangles[0][0], b = mesh.triangles[0][1];
  const int tip = static_cast<int>(mesh.vertices.size());
  mesh.vertices.push_back(3.0 * mesh.vertices[idx(a)]);
  mesh.triangles.push_back({a, b, tip});
  mesh = with_single_region(std::move(mesh));
  const VertexCurvature c = vertex_curvatures(mesh);
  EXPECT_TRUE(all_values_finite(c));
  for (int v : {a, b, tip}) {
    EXPECT_EQ(c.mean[idx(v)], 0.0);
    EXPECT_EQ(c.gaussian[idx(v)], 0.0);
  }
  EXPECT_GT(c.mean[idx(mesh.triangles[0][2])], 0.0);  // a manifold neighbour is still estimated
}

TEST(VertexCurvature, ThrowsOnOutOfRangeIndexOrNonFiniteVertex) {
  TriangleMesh mesh = icosphere(0, 1.0);
  mesh.triangles[3][1] = 12;
  EXPECT_THROW(vertex_curvatures(mesh), InputError);
  mesh.triangles[3][1] = -1;
  EXPECT_THROW(vertex_curvatures(mesh), InputError);
  mesh = icosphere(0, 1.0);
  mesh.vertices[4][2] = std::nan("");
  EXPECT_THROW(vertex_curvatures(mesh), InputError);
}

// ---------------------------------------------------------------------------------------------
// (6) Scaling the mesh by λ scales H by 1/λ and K by 1/λ² (mixed areas by λ²).

TEST(VertexCurvature, ScalesAsInverseLengthAndInverseArea) {
  const double lambda = 3.7;
  for (const TriangleMesh& mesh : {icosphere(3, 1.0), torus_grid(48, 12, 1.0, 0.25)}) {
    TriangleMesh scaled = mesh;
    for (Vec3& v : scaled.vertices) v = lambda * v;
    const VertexCurvature c = vertex_curvatures(mesh);
    const VertexCurvature cs = vertex_curvatures(scaled);
    for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
      EXPECT_NEAR(cs.mean[v] * lambda, c.mean[v], 1e-12 * std::abs(c.mean[v]) + 1e-12);
      EXPECT_NEAR(cs.gaussian[v] * lambda * lambda, c.gaussian[v], 1e-11 * std::abs(c.gaussian[v]) + 1e-11);
      EXPECT_NEAR(cs.mixed_area[v], lambda * lambda * c.mixed_area[v], 1e-12 * cs.mixed_area[v]);
    }
  }
}

}  // namespace
}  // namespace nlgeo
