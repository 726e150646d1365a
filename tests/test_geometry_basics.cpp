// Grids, boundary-layer kernels, phase fields and the discrete surface-area identity, checked
// against exact integrals and the analytic ball.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/boundary_layer.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>
#include <nlgeo/geometry/uniform_grid.hpp>

namespace nlgeo {
namespace {

constexpr double pi = std::numbers::pi;

TEST(UniformGrid, LinearIndexRoundTripsAndIsXFastest) {
  const UniformGrid g{.dimension = 3, .origin = {-1.0, 0.5, 2.0}, .spacing = 0.25, .dims = {5, 3, 4}};
  EXPECT_EQ(g.node_count(), 60);
  EXPECT_EQ(g.linear_index({1, 0, 0}), 1);
  EXPECT_EQ(g.linear_index({0, 1, 0}), 5);
  EXPECT_EQ(g.linear_index({0, 0, 1}), 15);
  for (std::int64_t i = 0; i < g.node_count(); ++i) EXPECT_EQ(g.linear_index(g.coord(i)), i);
  const Vec3 p = g.position({2, 1, 3});
  EXPECT_DOUBLE_EQ(p[0], -0.5);
  EXPECT_DOUBLE_EQ(p[1], 0.75);
  EXPECT_DOUBLE_EQ(p[2], 2.75);
  EXPECT_DOUBLE_EQ(g.cell_volume(), 0.25 * 0.25 * 0.25);
  const UniformGrid line{.dimension = 1, .origin = {0.0, 0.0, 0.0}, .spacing = 0.1, .dims = {11, 1, 1}};
  EXPECT_DOUBLE_EQ(line.cell_volume(), 0.1);
}

TEST(UniformGrid, ActiveSetFindsExactlyItsNodes) {
  ActiveSet active;
  active.grid = UniformGrid{.dimension = 3, .origin = {0, 0, 0}, .spacing = 1.0, .dims = {4, 4, 4}};
  active.nodes = {1, 7, 20, 63};
  for (std::size_t a = 0; a < active.size(); ++a) EXPECT_EQ(active.find(active.coord(a)), static_cast<std::int64_t>(a));
  EXPECT_EQ(active.find({0, 0, 0}), -1);
  EXPECT_EQ(active.find({4, 0, 0}), -1);  // outside the grid
  // find_near agrees with find for every node of the grid (and a few outside), from every entry.
  for (std::size_t from = 0; from < active.size(); ++from)
    for (int z = -1; z <= 4; ++z)
      for (int y = -1; y <= 4; ++y)
        for (int x = -1; x <= 4; ++x) ASSERT_EQ(active.find_near({x, y, z}, from), active.find({x, y, z})) << x << ' ' << y << ' ' << z;
  const GridField f{.name = "f", .components = 1, .values = {1.0, 2.0, 3.0, 4.0}, .single_precision = false};
  const std::vector<double> dense = expand_to_dense(active, f, -9.0);
  ASSERT_EQ(dense.size(), 64u);
  EXPECT_EQ(dense[7], 2.0);
  EXPECT_EQ(dense[63], 4.0);
  EXPECT_EQ(dense[0], -9.0);
}

/// ∫ ζ^b_ε over the signed distance by the midpoint rule, over [−3ε, 3ε] (covers every support).
double layer_integral(const BoundaryLayerOptions& o) {
  const int n = 600000;
  const double a = -3.0 * o.epsilon * std::max(1.0, o.sigma), b = 3.0 * o.epsilon * std::max(1.0, o.sigma);
  const double ds = (b - a) / n;
  double sum = 0.0;
  for (int i = 0; i < n; ++i) sum += boundary_layer(o, a + (i + 0.5) * ds);
  return sum * ds;
}

TEST(BoundaryLayer, EveryKernelHasUnitMass) {
  // ∫_0^σ ζ^b = 1 (section 3.3) for every kernel; ddm-tanh is truncated at 3ε: mass tanh(9).
  for (const char* name : {"constant", "smooth", "ddm-clamp"}) {
    const BoundaryLayerOptions o{.kernel = parse_layer_kernel(name), .epsilon = 0.03, .sigma = 1.0};
    EXPECT_NEAR(layer_integral(o), 1.0, 2e-5) << name;  // midpoint rule on a jump: error ≤ ds/ε
  }
  const BoundaryLayerOptions half{.kernel = LayerKernel::constant, .epsilon = 0.1, .sigma = 0.5};
  EXPECT_NEAR(layer_integral(half), 1.0, 2e-5);
  EXPECT_DOUBLE_EQ(boundary_layer(half, -0.01), 2.0 / 0.1);  // Example 1: ζ^b = 2 on (0, 1/2)
  const BoundaryLayerOptions tanh_layer{.kernel = LayerKernel::ddm_tanh, .epsilon = 0.05, .sigma = 1.0};
  EXPECT_NEAR(layer_integral(tanh_layer), std::tanh(9.0), 1e-8);
}

TEST(BoundaryLayer, OneSidedKernelsVanishOutsideTheDomain) {
  for (const char* name : {"constant", "smooth", "ddm-clamp"}) {
    const BoundaryLayerOptions o{.kernel = parse_layer_kernel(name), .epsilon = 0.1, .sigma = 1.0};
    EXPECT_EQ(boundary_layer(o, 0.05), 0.0) << name;
    EXPECT_EQ(boundary_layer(o, -0.11), 0.0) << name;
    EXPECT_GT(boundary_layer(o, -0.05), 0.0) << name;
  }
}

TEST(BoundaryLayer, StepKernelsCountNodesOnTheirJumpsHalf) {
  // A CAD face on a grid plane puts a layer of nodes exactly on Γ: they get half weight.
  const BoundaryLayerOptions c{.kernel = LayerKernel::constant, .epsilon = 0.25, .sigma = 1.0};
  EXPECT_DOUBLE_EQ(boundary_layer(c, 0.0), 0.5 / 0.25);
  EXPECT_DOUBLE_EQ(boundary_layer(c, -0.25), 0.5 / 0.25);
  EXPECT_EQ(boundary_layer({.kernel = LayerKernel::smooth, .epsilon = 0.25, .sigma = 1.0}, 0.0), 0.0);
  // A slab |z| < 1 sampled at h = 0.25 with nodes on its faces: the area per unit footprint is 2.
  double sum = 0.0;
  for (int k = -8; k <= 8; ++k) sum += boundary_layer(c, std::abs(k * 0.25) - 1.0) * 0.25;
  EXPECT_DOUBLE_EQ(sum, 2.0);
}

TEST(BoundaryLayer, DdmLayersAreTheGradientOfTheirPhaseFields) {
  // eq. (20b): ζ^b_ε = |∇φ_ε|, with |∇s| = 1 so |dφ/ds| is the gradient's magnitude.
  const double eps = 0.2, ds = 1e-6;
  for (double s : {-0.35, -0.15, -0.05, 0.05, 0.15, 0.4}) {
    const double dtanh = (phase_field(PhaseField::tanh, eps, s + ds) - phase_field(PhaseField::tanh, eps, s - ds)) / (2 * ds);
    EXPECT_NEAR(std::abs(dtanh), boundary_layer({.kernel = LayerKernel::ddm_tanh, .epsilon = eps, .sigma = 1.0}, s), 1e-6) << s;
    if (s < 0.0 && s > -eps) {
      const double dclamp = (phase_field(PhaseField::clamp, eps, s + ds) - phase_field(PhaseField::clamp, eps, s - ds)) / (2 * ds);
      EXPECT_NEAR(std::abs(dclamp), boundary_layer({.kernel = LayerKernel::ddm_clamp, .epsilon = eps, .sigma = 1.0}, s), 1e-6);
    }
  }
  EXPECT_DOUBLE_EQ(phase_field(PhaseField::tanh, eps, 0.0), 0.5);
  EXPECT_DOUBLE_EQ(phase_field(PhaseField::clamp, eps, -1.0), 1.0);
  EXPECT_DOUBLE_EQ(phase_field(PhaseField::clamp, eps, 0.3), 0.0);
}

TEST(BoundaryLayer, RejectsBadParameters) {
  EXPECT_THROW(boundary_layer({.kernel = LayerKernel::constant, .epsilon = 0.0, .sigma = 1.0}, -0.1), ParameterError);
  EXPECT_THROW(phase_field(PhaseField::tanh, -1.0, 0.0), ParameterError);
  EXPECT_THROW(parse_layer_kernel("gaussian"), ParameterError);
  EXPECT_THROW(parse_phase_field("step"), ParameterError);
}

/// Signed distances of a ball of radius R at all nodes of a cube grid of spacing h.
std::vector<double> ball_distances(double radius, double h, std::vector<double>* jacobian) {
  std::vector<double> s;
  const int n = static_cast<int>(std::ceil(1.2 * radius / h));
  for (int k = -n; k <= n; ++k)
    for (int j = -n; j <= n; ++j)
      for (int i = -n; i <= n; ++i) {
        // Offset the lattice so no node sits at the centre or on a symmetry-induced tie.
        const double r = std::sqrt((i + 0.31) * (i + 0.31) + (j + 0.17) * (j + 0.17) + (k + 0.43) * (k + 0.43)) * h;
        s.push_back(r - radius);
        // |J| = Π(1 + s κ_k) with κ = 1/R: (1 + s/R)².
        if (jacobian) jacobian->push_back((1.0 + (r - radius) / radius) * (1.0 + (r - radius) / radius));
      }
  return s;
}

TEST(AreaIdentity, BallLayerSumHasThePredictedCurvatureBiasAndTheJacobianRemovesIt) {
  // ∫_Ω ζ^b_ε(d) dx = |Γ| ∫ ζ^b(r) (1 − εr/R)² dr, so the plain sum is off by
  // −2(ε/R) m1 + (ε/R)² m2 with m_k the kernel's moments; the Jacobian removes exactly that.
  const double R = 0.5, h = 1.0 / 128.0, eps = 3.0 * h;
  std::vector<double> jac;
  const std::vector<double> s = ball_distances(R, h, &jac);
  const double area = 4.0 * pi * R * R;
  struct Case {
    LayerKernel kernel;
    double m1, m2;  // ∫ ζ^b r dr, ∫ ζ^b r² dr on (0, 1)
    double quadrature_tolerance;
  };
  const Case cases[] = {{LayerKernel::constant, 0.5, 1.0 / 3.0, 2e-3}, {LayerKernel::smooth, 0.5, 1.0 / 3.0 - 1.0 / (2.0 * pi * pi), 1e-4}};
  for (const Case& c : cases) {
    const BoundaryLayerOptions o{.kernel = c.kernel, .epsilon = eps, .sigma = 1.0};
    const AreaIdentity a = area_identity(s, h * h * h, o, area, jac);
    const double predicted = -2.0 * (eps / R) * c.m1 + (eps / R) * (eps / R) * c.m2;
    EXPECT_NEAR(a.relative_error, predicted, c.quadrature_tolerance) << to_string(c.kernel);
    EXPECT_NEAR(a.relative_error_corrected, 0.0, c.quadrature_tolerance) << to_string(c.kernel);
    EXPECT_GT(std::abs(a.relative_error), 10.0 * std::abs(a.relative_error_corrected)) << to_string(c.kernel);
  }
}

TEST(AreaIdentity, SmoothKernelSumsAreFarMoreAccurateThanTheConstantKernel) {
  // With ε = 3h fixed in voxels, the point-sampled constant layer (a jump at d = 0 and d = ε)
  // keeps an O(1)-in-h quadrature error (measured ≈ 6e-4 at h = 1/32 … 1/128), while the smooth
  // layer, zero with zero slope at both ends, sums to ~1e-5: both Jacobian-corrected.
  const double R = 0.5;
  for (double h : {1.0 / 32.0, 1.0 / 64.0}) {
    std::vector<double> jac;
    const std::vector<double> s = ball_distances(R, h, &jac);
    const double area = 4.0 * pi * R * R;
    const AreaIdentity smooth = area_identity(s, h * h * h, {.kernel = LayerKernel::smooth, .epsilon = 3.0 * h, .sigma = 1.0}, area, jac);
    const AreaIdentity constant =
        area_identity(s, h * h * h, {.kernel = LayerKernel::constant, .epsilon = 3.0 * h, .sigma = 1.0}, area, jac);
    EXPECT_LT(std::abs(smooth.relative_error_corrected), 1e-4) << h;
    EXPECT_GT(std::abs(constant.relative_error_corrected), 10.0 * std::abs(smooth.relative_error_corrected)) << h;
  }
}

TEST(TriangleMesh, BoxAreaVolumeAndWeldingAreExact) {
  const TriangleMesh box = tessellate_box({0, 0, 0}, {1, 2, 3});
  EXPECT_DOUBLE_EQ(surface_area(box), 2.0 * (2.0 + 3.0 + 6.0));
  EXPECT_NEAR(signed_volume(box), 6.0, 1e-14);
  // Unweld (one vertex per corner, as STL stores it) and weld back.
  TriangleMesh soup;
  soup.region_names = box.region_names;
  for (std::size_t t = 0; t < box.triangles.size(); ++t) {
    std::array<int, 3> tri{};
    for (int k = 0; k < 3; ++k) {
      tri[static_cast<std::size_t>(k)] = static_cast<int>(soup.vertices.size());
      soup.vertices.push_back(box.vertices[static_cast<std::size_t>(box.triangles[t][static_cast<std::size_t>(k)])]);
    }
    soup.triangles.push_back(tri);
    soup.triangle_region.push_back(0);
  }
  const TriangleMesh welded = weld_identical_vertices(soup);
  EXPECT_EQ(welded.vertices.size(), 8u);
  EXPECT_NEAR(signed_volume(welded), 6.0, 1e-14);
}

TEST(TriangleMesh, PointTriangleDistanceMatchesDenseSampling) {
  const Vec3 a{0, 0, 0}, b{1, 0, 0}, c{0.2, 0.9, 0.1};
  const int n = 400;
  for (const Vec3& x : {Vec3{0.3, 0.3, 0.5}, Vec3{-0.5, -0.2, 0.1}, Vec3{1.5, 0.5, -0.3}, Vec3{0.1, 2.0, 0.0}}) {
    Vec3 q{};
    int feature = -1;
    const double d = std::sqrt(point_triangle_squared_distance(x, a, b, c, &q, &feature));
    double best = 1e300;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j) {
        const double u = static_cast<double>(i) / n, v = static_cast<double>(j) / n;
        best = std::min(best, norm(x - (a + u * (b - a) + v * (c - a))));
      }
    // The sample's spacing bounds how far the sampled minimum can sit above the true one.
    EXPECT_LE(d, best + 1e-12);
    EXPECT_GE(d, best - 1.5 / n);
    EXPECT_NEAR(norm(x - q), d, 1e-14);
    EXPECT_GE(feature, 0);
  }
}

}  // namespace
}  // namespace nlgeo
