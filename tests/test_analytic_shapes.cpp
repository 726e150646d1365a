// Tests of the analytic shapes: every shape's s, n, p and curvatures are checked against
// independent oracles (finite differences of s, brute force over a dense sample of Γ, Monte Carlo
// volume, inside predicates written here from the geometry), and the tessellations against the
// shapes (closedness, vertices on Γ, volume converging at second order).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <iomanip>
#include <map>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/errors.hpp>

namespace nlgeo {
namespace {

constexpr double pi = std::numbers::pi;

// ---- Test-side geometry, written independently of analytic_shapes.cpp ------------------------

/// Orthonormal frame (u, v, a) around an axis through c.
struct Frame {
  Vec3 c, a, u, v;
  Frame(const Vec3& center, const Vec3& axis) : c(center), a(normalized(axis)) {
    const Vec3 helper = std::abs(a[0]) < 0.6 ? Vec3{1.0, 0.0, 0.0} : Vec3{0.0, 1.0, 0.0};
    u = normalized(cross(a, helper));
    v = cross(a, u);
  }
  double axial(const Vec3& x) const { return dot(x - c, a); }
  double radial(const Vec3& x) const { return norm((x - c) - axial(x) * a); }
  Vec3 radial_direction(const Vec3& x) const { return normalized((x - c) - axial(x) * a); }
  Vec3 point(double rho, double phi, double t) const { return c + (rho * std::cos(phi)) * u + (rho * std::sin(phi)) * v + t * a; }
};

/// Everything the generic checks need to know about one shape.
struct ShapeCase {
  std::string label;
  std::unique_ptr<AnalyticShape> shape;
  /// Characteristic length: tolerances scale with it.
  double scale = 1.0;
  /// Inside predicate from the geometry (not from s).
  std::function<bool(const Vec3&)> inside;
  /// True when s is smooth in a ball of radius m around x (x is at least m from the medial axis,
  /// edges and other kinks of s).
  std::function<bool(const Vec3&, double)> smooth;
  /// True when, in addition, the closest point lies on a smooth part of Γ (not an edge or corner),
  /// so that principal curvatures are classical.
  std::function<bool(const Vec3&, double)> closest_on_smooth_part;
  /// Dense sample of Γ and a rigorous bound on the distance from any point of Γ to the sample.
  std::vector<Vec3> surface_samples;
  double cover = 0.0;
};

ShapeCase interval_case() {
  const double a = -0.3, b = 1.1;
  ShapeCase sc;
  sc.label = "interval";
  sc.shape = make_interval(a, b);
  sc.scale = b - a;
  sc.inside = [=](const Vec3& x) { return x[0] > a && x[0] < b; };
  sc.smooth = [=](const Vec3& x, double m) { return std::abs(x[0] - 0.5 * (a + b)) > m; };
  sc.closest_on_smooth_part = sc.smooth;
  sc.surface_samples = {{a, 0.0, 0.0}, {b, 0.0, 0.0}};
  sc.cover = 0.0;
  return sc;
}

ShapeCase disc_case() {
  const Vec3 c{0.2, -0.1, 0.0};
  const double R = 0.7;
  ShapeCase sc;
  sc.label = "disc";
  sc.shape = make_disc(c, R);
  sc.scale = R;
  auto planar = [=](const Vec3& x) { return std::hypot(x[0] - c[0], x[1] - c[1]); };
  sc.inside = [=](const Vec3& x) { return planar(x) < R; };
  sc.smooth = [=](const Vec3& x, double m) { return planar(x) > m; };
  sc.closest_on_smooth_part = sc.smooth;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double phi = 2.0 * pi * i / n;
    sc.surface_samples.push_back({c[0] + R * std::cos(phi), c[1] + R * std::sin(phi), 0.0});
  }
  sc.cover = R * (pi / n);
  return sc;
}

ShapeCase ball_case() {
  const Vec3 c{0.1, -0.2, 0.3};
  const double R = 0.8;
  ShapeCase sc;
  sc.label = "ball";
  sc.shape = make_ball(c, R);
  sc.scale = R;
  sc.inside = [=](const Vec3& x) { return norm(x - c) < R; };
  sc.smooth = [=](const Vec3& x, double m) { return norm(x - c) > m; };
  sc.closest_on_smooth_part = sc.smooth;
  const int n_theta = 200, n_phi = 400;
  for (int i = 0; i <= n_theta; ++i) {
    const double th = pi * i / n_theta;
    for (int j = 0; j < n_phi; ++j) {
      const double ph = 2.0 * pi * j / n_phi;
      sc.surface_samples.push_back(c + R * Vec3{std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)});
    }
  }
  // Path along the parallel, then along the meridian, to the nearest sample.
  sc.cover = 0.5 * R * (pi / n_theta + 2.0 * pi / n_phi);
  return sc;
}

ShapeCase box_case() {
  const Vec3 lo{-0.5, -0.2, 0.1}, hi{0.7, 0.4, 0.9};
  ShapeCase sc;
  sc.label = "box";
  sc.shape = make_box(lo, hi);
  sc.scale = 0.6;
  auto q = [=](const Vec3& x) {
    Vec3 out{};
    for (int k = 0; k < 3; ++k) out[k] = std::max(lo[k] - x[k], x[k] - hi[k]);
    return out;
  };
  sc.inside = [=](const Vec3& x) {
    const Vec3 qq = q(x);
    return qq[0] < 0.0 && qq[1] < 0.0 && qq[2] < 0.0;
  };
  // Outside a convex set the distance is C^1,1 (smooth up to kinks of the Hessian, harmless for
  // central differences); inside it kinks on the medial axis, where the two largest q tie.
  auto smooth = [=](const Vec3& x, double m) {
    Vec3 qq = q(x);
    std::sort(qq.begin(), qq.end());
    if (qq[2] > m) return true;
    return qq[2] < -m && qq[2] - qq[1] > m;
  };
  sc.smooth = smooth;
  sc.closest_on_smooth_part = [=](const Vec3& x, double m) {
    if (!smooth(x, m)) return false;
    Vec3 qq = q(x);
    std::sort(qq.begin(), qq.end());
    return qq[2] < 0.0 || qq[1] < -m;  // inside, or outside in the region of a single face
  };
  const int n = 120;
  for (int k = 0; k < 3; ++k) {
    const int ku = (k + 1) % 3, kv = (k + 2) % 3;
    for (int side = 0; side < 2; ++side) {
      for (int i = 0; i <= n; ++i) {
        for (int j = 0; j <= n; ++j) {
          Vec3 p{};
          p[k] = side ? hi[k] : lo[k];
          p[ku] = lo[ku] + (hi[ku] - lo[ku]) * i / n;
          p[kv] = lo[kv] + (hi[kv] - lo[kv]) * j / n;
          sc.surface_samples.push_back(p);
        }
      }
    }
  }
  const Vec3 e = hi - lo;
  sc.cover = 0.5 * std::max({std::hypot(e[0], e[1]), std::hypot(e[1], e[2]), std::hypot(e[2], e[0])}) / n;
  return sc;
}

ShapeCase cylinder_case() {
  const Vec3 c{0.1, 0.2, -0.1}, axis{1.0, 2.0, 2.0};
  const double r = 0.4, h = 0.6;
  const Frame f(c, axis);
  ShapeCase sc;
  sc.label = "cylinder";
  sc.shape = make_cylinder(c, axis, r, h);
  sc.scale = r;
  sc.inside = [=](const Vec3& x) { return f.radial(x) < r && std::abs(f.axial(x)) < h; };
  auto smooth = [=](const Vec3& x, double m) {
    const double q_rho = f.radial(x) - r, q_t = std::abs(f.axial(x)) - h;
    if (std::max(q_rho, q_t) > m) return true;
    return std::max(q_rho, q_t) < -m && std::abs(q_rho - q_t) > m && f.radial(x) > m && std::abs(f.axial(x)) > m;
  };
  sc.smooth = smooth;
  sc.closest_on_smooth_part = [=](const Vec3& x, double m) {
    if (!smooth(x, m)) return false;
    const double q_rho = f.radial(x) - r, q_t = std::abs(f.axial(x)) - h;
    return std::max(q_rho, q_t) < 0.0 || std::min(q_rho, q_t) < -m;  // not in a rim region
  };
  const int n_phi = 600, n_t = 150, n_rho = 60;
  for (int j = 0; j < n_phi; ++j) {
    const double ph = 2.0 * pi * j / n_phi;
    for (int i = 0; i <= n_t; ++i) sc.surface_samples.push_back(f.point(r, ph, -h + 2.0 * h * i / n_t));
    for (int i = 0; i <= n_rho; ++i) {
      sc.surface_samples.push_back(f.point(r * i / n_rho, ph, h));
      sc.surface_samples.push_back(f.point(r * i / n_rho, ph, -h));
    }
  }
  sc.cover = std::max(0.5 * (r * 2.0 * pi / n_phi + 2.0 * h / n_t), 0.5 * (r * 2.0 * pi / n_phi + r / n_rho));
  return sc;
}

ShapeCase torus_case() {
  const Vec3 c{-0.1, 0.1, 0.2}, axis{2.0, -1.0, 2.0};
  const double R = 0.8, r = 0.3;
  const Frame f(c, axis);
  ShapeCase sc;
  sc.label = "torus";
  sc.shape = make_torus(c, axis, R, r);
  sc.scale = r;
  auto tube = [=](const Vec3& x) { return std::hypot(f.radial(x) - R, f.axial(x)); };
  sc.inside = [=](const Vec3& x) { return tube(x) < r; };
  sc.smooth = [=](const Vec3& x, double m) { return f.radial(x) > m && tube(x) > m; };
  sc.closest_on_smooth_part = sc.smooth;
  const int n_phi = 600, n_theta = 240;
  for (int i = 0; i < n_phi; ++i) {
    const double ph = 2.0 * pi * i / n_phi;
    for (int j = 0; j < n_theta; ++j) {
      const double th = 2.0 * pi * j / n_theta;
      sc.surface_samples.push_back(f.point(R + r * std::cos(th), ph, r * std::sin(th)));
    }
  }
  sc.cover = 0.5 * ((R + r) * 2.0 * pi / n_phi + r * 2.0 * pi / n_theta);
  return sc;
}

std::vector<ShapeCase> all_cases() {
  std::vector<ShapeCase> cases;
  cases.push_back(interval_case());
  cases.push_back(disc_case());
  cases.push_back(ball_case());
  cases.push_back(box_case());
  cases.push_back(cylinder_case());
  cases.push_back(torus_case());
  return cases;
}

/// Uniform random points in the shape's bounds grown by `pad` on the axes the shape uses; unused
/// axes stay 0.
std::vector<Vec3> random_points(const AnalyticShape& shape, double pad, int count, unsigned seed) {
  std::mt19937_64 rng(seed);
  const BoundingBox b = shape.bounds();
  std::vector<Vec3> points;
  for (int i = 0; i < count; ++i) {
    Vec3 x{};
    for (int k = 0; k < shape.dimension(); ++k) {
      std::uniform_real_distribution<double> d(b.min[k] - pad, b.max[k] + pad);
      x[k] = d(rng);
    }
    points.push_back(x);
  }
  return points;
}

double s_at(const AnalyticShape& shape, const Vec3& x) { return shape.query(x).s; }

std::string sci(double v) {
  std::ostringstream out;
  out << std::scientific << std::setprecision(3) << v;
  return out.str();
}

/// Records a measured number in the XML report (--gtest_output=xml) so runs can be compared.
void record(const std::string& key, double v) { ::testing::Test::RecordProperty(key, sci(v)); }

Vec3 unit(int k) {
  Vec3 e{};
  e[k] = 1.0;
  return e;
}

/// Central-difference gradient of s with step h.
Vec3 fd_gradient(const AnalyticShape& shape, const Vec3& x, double h) {
  Vec3 g{};
  for (int k = 0; k < 3; ++k) g[k] = (s_at(shape, x + h * unit(k)) - s_at(shape, x - h * unit(k))) / (2.0 * h);
  return g;
}

using Mat3 = std::array<Vec3, 3>;

/// Second-difference Hessian of s with step h (only s values are used).
Mat3 fd_hessian(const AnalyticShape& shape, const Vec3& x, double h) {
  Mat3 H{};
  const double s0 = s_at(shape, x);
  for (int i = 0; i < 3; ++i) {
    const Vec3 ei = h * unit(i);
    H[i][i] = (s_at(shape, x + ei) - 2.0 * s0 + s_at(shape, x - ei)) / (h * h);
    for (int j = i + 1; j < 3; ++j) {
      const Vec3 ej = h * unit(j);
      H[i][j] = H[j][i] =
          (s_at(shape, x + ei + ej) - s_at(shape, x + ei - ej) - s_at(shape, x - ei + ej) + s_at(shape, x - ei - ej)) / (4.0 * h * h);
    }
  }
  return H;
}

Vec3 mul(const Mat3& H, const Vec3& v) { return {dot(H[0], v), dot(H[1], v), dot(H[2], v)}; }

/// Two unit vectors completing n to an orthonormal basis.
std::pair<Vec3, Vec3> tangents(const Vec3& n) {
  const Vec3 helper = std::abs(n[0]) < 0.6 ? Vec3{1.0, 0.0, 0.0} : Vec3{0.0, 1.0, 0.0};
  const Vec3 t1 = normalized(cross(n, helper));
  return {t1, cross(n, t1)};
}

}  // namespace

// ---- Distance, normal, closest point ---------------------------------------------------------

// ∇s by central differences has unit length and equals the returned normal wherever s is smooth.
TEST(AnalyticShapes, GradientHasUnitLengthAndEqualsNormal) {
  for (const ShapeCase& sc : all_cases()) {
    const AnalyticShape& shape = *sc.shape;
    const double h = 1e-6 * sc.scale;
    double worst_length = 0.0, worst_normal = 0.0;
    int tested = 0;
    for (const Vec3& x : random_points(shape, 0.5 * sc.scale, 3000, 11)) {
      if (!sc.smooth(x, 1e-3 * sc.scale)) continue;
      ++tested;
      const Vec3 g = fd_gradient(shape, x, h);
      const SurfacePoint sp = shape.query(x);
      worst_length = std::max(worst_length, std::abs(norm(g) - 1.0));
      worst_normal = std::max(worst_normal, norm(g - sp.normal));
      ASSERT_NEAR(norm(sp.normal), 1.0, 1e-14) << sc.label;
    }
    EXPECT_GT(tested, 1500) << sc.label;
    EXPECT_LT(worst_length, 1e-8) << sc.label;
    EXPECT_LT(worst_normal, 1e-8) << sc.label;
    record(sc.label + "_worst_gradient_length_error", worst_length);
    record(sc.label + "_worst_normal_error", worst_normal);
  }
}

// p = x − s n is the returned closest point, lies on Γ (s(p) = 0) and is |s| away from x.
TEST(AnalyticShapes, ClosestPointIsOnSurfaceAtDistanceAbsS) {
  for (const ShapeCase& sc : all_cases()) {
    const AnalyticShape& shape = *sc.shape;
    const double tol = 1e-12 * sc.scale;
    for (const Vec3& x : random_points(shape, 0.5 * sc.scale, 3000, 12)) {
      const SurfacePoint sp = shape.query(x);
      const Vec3 p = x - sp.s * sp.normal;
      ASSERT_LT(norm(p - sp.closest), tol) << sc.label;
      ASSERT_LT(std::abs(s_at(shape, sp.closest)), tol) << sc.label;
      ASSERT_NEAR(norm(x - sp.closest), std::abs(sp.s), tol) << sc.label;
      ASSERT_EQ(sp.triangle, -1);
      ASSERT_EQ(sp.region, 0);
    }
  }
}

// |s| equals the brute-force minimum distance to a dense sample of Γ, within the sample's covering
// radius (samples lie on Γ, so the brute force can never be below the true distance).
TEST(AnalyticShapes, DistanceMatchesBruteForceOverDenseSurfaceSample) {
  for (const ShapeCase& sc : all_cases()) {
    const AnalyticShape& shape = *sc.shape;
    const double tol = 1e-12 * sc.scale;
    double worst_excess = 0.0;
    for (const Vec3& x : random_points(shape, 0.5 * sc.scale, 150, 13)) {
      double brute = std::numeric_limits<double>::infinity();
      for (const Vec3& y : sc.surface_samples) brute = std::min(brute, squared_norm(x - y));
      brute = std::sqrt(brute);
      const double d = std::abs(shape.query(x).s);
      ASSERT_GE(brute, d - tol) << sc.label << " x = " << x[0] << " " << x[1] << " " << x[2];
      ASSERT_LE(brute, d + sc.cover + tol) << sc.label << " x = " << x[0] << " " << x[1] << " " << x[2];
      worst_excess = std::max(worst_excess, brute - d);
    }
    record(sc.label + "_brute_force_worst_excess", worst_excess);
    record(sc.label + "_brute_force_cover", sc.cover);
  }
}

// s < 0 exactly at the points the geometric inside predicate accepts.
TEST(AnalyticShapes, IsNegativeInsideAndPositiveOutside) {
  for (const ShapeCase& sc : all_cases()) {
    int inside = 0, outside = 0;
    for (const Vec3& x : random_points(*sc.shape, 0.5 * sc.scale, 4000, 14)) {
      const double s = sc.shape->query(x).s;
      if (std::abs(s) < 1e-12 * sc.scale) continue;
      if (sc.inside(x)) {
        ++inside;
        ASSERT_LT(s, 0.0) << sc.label;
      } else {
        ++outside;
        ASSERT_GT(s, 0.0) << sc.label;
      }
    }
    EXPECT_GT(inside, 100) << sc.label;
    EXPECT_GT(outside, 100) << sc.label;
  }
  // Named points, including the torus centre (outside: the hole) and a point of its core circle.
  EXPECT_NEAR(make_ball({1, 2, 3}, 2.0)->query({1, 2, 3}).s, -2.0, 1e-15);
  EXPECT_NEAR(make_box({0, 0, 0}, {2, 4, 6})->query({1, 2, 3}).s, -1.0, 1e-15);
  EXPECT_NEAR(make_box({0, 0, 0}, {1, 1, 1})->query({2, 2, 2}).s, std::sqrt(3.0), 1e-15);
  EXPECT_NEAR(make_cylinder({0, 0, 0}, {0, 0, 1}, 1.0, 2.0)->query({2, 0, 3}).s, std::sqrt(2.0), 1e-15);
  EXPECT_NEAR(make_cylinder({0, 0, 0}, {0, 0, 1}, 1.0, 2.0)->query({0, 0, 0}).s, -1.0, 1e-15);
  EXPECT_NEAR(make_torus({0, 0, 0}, {0, 0, 1}, 2.0, 0.5)->query({0, 0, 0}).s, 1.5, 1e-15);
  EXPECT_NEAR(make_torus({0, 0, 0}, {0, 0, 1}, 2.0, 0.5)->query({0, 2, 0}).s, -0.5, 1e-15);
  EXPECT_NEAR(make_interval(0.0, 1.0)->query({0.25, 7, 7}).s, -0.25, 1e-15);
  EXPECT_NEAR(make_disc({0, 0, 0}, 1.0)->query({3, 4, 9}).s, 4.0, 1e-15);
}

// The lower-dimensional shapes ignore the coordinates they do not use.
TEST(AnalyticShapes, LowerDimensionalShapesIgnoreUnusedCoordinates) {
  const auto interval = make_interval(-1.0, 2.0);
  const auto disc = make_disc({0.5, 0.25, 0.0}, 1.5);
  for (const Vec3& x : random_points(*make_ball({0, 0, 0}, 3.0), 0.0, 200, 15)) {
    EXPECT_EQ(interval->query(x).s, interval->query({x[0], 0.0, 0.0}).s);
    EXPECT_EQ(disc->query(x).s, disc->query({x[0], x[1], 0.0}).s);
    EXPECT_EQ(disc->query(x).normal[2], 0.0);
    EXPECT_EQ(disc->query(x).closest[2], x[2]);
  }
  EXPECT_EQ(interval->dimension(), 1);
  EXPECT_EQ(disc->dimension(), 2);
}

// Medial-axis and other degenerate points give a finite s, a unit normal and a closest point on Γ
// at distance |s| (the choice there is arbitrary but must be valid).
TEST(AnalyticShapes, DegeneratePointsGiveValidUnitNormal) {
  const double tiny = 1e-310;  // subnormal offsets: |v|² underflows to 0
  struct Probe {
    std::unique_ptr<AnalyticShape> shape;
    std::vector<Vec3> points;
  };
  std::vector<Probe> probes;
  probes.push_back({make_interval(-1.0, 3.0), {{1.0, 0, 0}, {1.0 + tiny, 0, 0}}});
  probes.push_back({make_disc({0.5, 0.5, 0}, 1.0), {{0.5, 0.5, 0}, {0.5 + tiny, 0.5, 2.0}, {0.5, 0.5 - tiny, 0}}});
  probes.push_back({make_ball({1, 2, 3}, 1.0), {{1, 2, 3}, {1 + tiny, 2, 3 - tiny}, {1, 2 + 4.9e-324, 3}}});
  probes.push_back({make_box({-1, -1, -1}, {1, 1, 1}),
                    {{0, 0, 0}, {0.5, 0.5, 0.5}, {0.5, 0.5, 0}, {0, 0.3, 0}, {1, 1, 1}, {1 + tiny, 1, 1}, {2, 2, 2}}});
  probes.push_back({make_cylinder({0, 0, 0}, {0, 0, 1}, 1.0, 2.0),
                    {{0, 0, 0}, {0, 0, 1.5}, {0, 0, 1.0}, {tiny, 0, 0}, {0, 0, 3}, {1, 0, 2}, {2, 0, 3}}});
  probes.push_back({make_cylinder({0, 0, 0}, {0, 0, -1}, 1.0, 0.5), {{0, 0, 0}, {0.2, 0, 0}}});
  probes.push_back({make_torus({0, 0, 0}, {0, 0, 1}, 2.0, 0.5), {{0, 0, 0}, {0, 0, 1}, {0, 0, -5}, {2, 0, 0}, {0, -2, 0}, {tiny, 0, 0}}});
  probes.push_back({make_torus({1, 1, 1}, {1, 1, 1}, 2.0, 0.5), {{1, 1, 1}, {3, 3, 3}}});
  for (const Probe& probe : probes) {
    for (const Vec3& x : probe.points) {
      const SurfacePoint sp = probe.shape->query(x);
      const auto kappa = probe.shape->principal_curvatures(x);
      ASSERT_TRUE(std::isfinite(sp.s) && all_finite(sp.normal) && all_finite(sp.closest)) << probe.shape->name();
      ASSERT_TRUE(std::isfinite(kappa[0]) && std::isfinite(kappa[1])) << probe.shape->name();
      EXPECT_NEAR(norm(sp.normal), 1.0, 1e-15) << probe.shape->name() << " " << x[0] << " " << x[1] << " " << x[2];
      EXPECT_LT(std::abs(probe.shape->query(sp.closest).s), 1e-14) << probe.shape->name();
      EXPECT_NEAR(norm(x - sp.closest), std::abs(sp.s), 1e-14) << probe.shape->name();
      EXPECT_LT(norm(x - sp.s * sp.normal - sp.closest), 1e-14) << probe.shape->name();
    }
  }
  // Far away, still finite and unit.
  const auto torus = make_torus({0, 0, 0}, {0, 1, 0}, 2.0, 0.5);
  const SurfacePoint far = torus->query({1e200, -1e200, 1e200});
  EXPECT_TRUE(std::isfinite(far.s));
  EXPECT_NEAR(norm(far.normal), 1.0, 1e-15);
}

TEST(AnalyticShapes, NonFiniteQueryPointThrows) {
  const Vec3 bad{std::nan(""), 0.0, 0.0};
  for (const ShapeCase& sc : all_cases()) {
    EXPECT_THROW(sc.shape->query(bad), ParameterError) << sc.label;
    EXPECT_THROW(sc.shape->principal_curvatures(bad), ParameterError) << sc.label;
  }
}

// ---- Curvature -------------------------------------------------------------------------------

// Where s is smooth, x = p + s n and ∇n = Hess s has eigenvalue 0 along n and κ_k / (1 + s κ_k)
// along the principal directions at p (the parallel surface at distance s has radii 1/κ_k + s).
// So the tangential eigenvalues λ_k of the FD Hessian give κ_k = λ_k / (1 − s λ_k), and
// tr Hess s = Σ_k κ_k / (1 + s κ_k).
TEST(AnalyticShapes, CurvatureMatchesHessianOfDistance) {
  for (const ShapeCase& sc : all_cases()) {
    const AnalyticShape& shape = *sc.shape;
    const double h = 1e-4 * sc.scale;
    const double band = 0.3 * sc.scale;
    double worst_kappa = 0.0, worst_trace = 0.0, worst_normal_row = 0.0;
    int tested = 0;
    for (const Vec3& x : random_points(shape, band, 20000, 16)) {
      if (tested >= 400) break;
      const SurfacePoint sp = shape.query(x);
      if (std::abs(sp.s) > band || !sc.closest_on_smooth_part(x, 20.0 * h)) continue;
      ++tested;
      const Mat3 H = fd_hessian(shape, x, h);
      const auto [t1, t2] = tangents(sp.normal);
      const double a = dot(t1, mul(H, t1)), d = dot(t2, mul(H, t2));
      const double b = 0.5 * (dot(t1, mul(H, t2)) + dot(t2, mul(H, t1)));
      const double mean = 0.5 * (a + d), radius = std::hypot(0.5 * (a - d), b);
      const std::array<double, 2> lambda{mean + radius, mean - radius};
      const auto kappa = shape.principal_curvatures(x);
      ASSERT_GE(kappa[0], kappa[1]) << sc.label;
      for (int k = 0; k < 2; ++k) {
        const double kappa_fd = lambda[static_cast<std::size_t>(k)] / (1.0 - sp.s * lambda[static_cast<std::size_t>(k)]);
        worst_kappa = std::max(worst_kappa, std::abs(kappa_fd - kappa[static_cast<std::size_t>(k)]) * sc.scale);
      }
      const double trace = H[0][0] + H[1][1] + H[2][2];
      const double trace_expected = kappa[0] / (1.0 + sp.s * kappa[0]) + kappa[1] / (1.0 + sp.s * kappa[1]);
      worst_trace = std::max(worst_trace, std::abs(trace - trace_expected) * sc.scale);
      worst_normal_row = std::max(worst_normal_row, norm(mul(H, sp.normal)) * sc.scale);
    }
    EXPECT_GE(tested, 400) << sc.label;
    // Errors are relative to 1/scale: O(h²) truncation plus O(ε s / h²) rounding; observed <= 5e-7.
    EXPECT_LT(worst_kappa, 2e-6) << sc.label;
    EXPECT_LT(worst_trace, 2e-6) << sc.label;
    EXPECT_LT(worst_normal_row, 2e-6) << sc.label;
    record(sc.label + "_worst_curvature_error_times_scale", worst_kappa);
    record(sc.label + "_worst_trace_error_times_scale", worst_trace);
  }
}

// Outside a cylinder rim the level sets are tubes around the rim circle; the along-rim Hessian
// eigenvalue gives the normal curvature (n · e_ρ)/r of the rim that principal_curvatures reports.
TEST(AnalyticShapes, CylinderRimCurvatureIsNormalCurvatureOfRimCircle) {
  const Vec3 c{0.1, 0.2, -0.1}, axis{1.0, 2.0, 2.0};
  const double r = 0.4, half = 0.6;
  const Frame f(c, axis);
  const auto cyl = make_cylinder(c, axis, r, half);
  const double h = 1e-4 * r;
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> angle(0.0, 2.0 * pi), offset(0.02, 0.3);
  double worst = 0.0;
  for (int i = 0; i < 200; ++i) {
    const double ph = angle(rng);
    const double sign = i % 2 ? 1.0 : -1.0;
    const Vec3 x = f.point(r + offset(rng), ph, sign * (half + offset(rng)));
    const SurfacePoint sp = cyl->query(x);
    const Vec3 tangent = cross(f.a, f.radial_direction(x));
    const double lambda = dot(tangent, mul(fd_hessian(*cyl, x, h), tangent));
    const auto kappa = cyl->principal_curvatures(x);
    EXPECT_NEAR(kappa[0], dot(sp.normal, f.radial_direction(x)) / r, 1e-12);
    EXPECT_EQ(kappa[1], 0.0);
    worst = std::max(worst, std::abs(lambda / (1.0 - sp.s * lambda) - kappa[0]) * r);
  }
  EXPECT_LT(worst, 2e-6);
  record("worst_rim_curvature_error_times_r", worst);
}

// Closed-form values on the torus: convex on the outer equator, a saddle on the inner one, and
// flat along the tube on the top circle.
TEST(AnalyticShapes, TorusCurvatureIsConvexOnOuterAndSaddleOnInnerEquator) {
  const double R = 2.0, r = 0.5;
  const auto torus = make_torus({0, 0, 0}, {0, 0, 1}, R, r);
  const auto outer = torus->principal_curvatures({2.7, 0, 0});
  const auto inner = torus->principal_curvatures({0, 1.2, 0});
  const auto top = torus->principal_curvatures({-2.0, 0, 0.9});
  EXPECT_NEAR(outer[0], 1.0 / r, 1e-14);
  EXPECT_NEAR(outer[1], 1.0 / (R + r), 1e-14);
  EXPECT_NEAR(inner[0], 1.0 / r, 1e-14);
  EXPECT_NEAR(inner[1], -1.0 / (R - r), 1e-14);
  EXPECT_NEAR(top[0], 1.0 / r, 1e-14);
  EXPECT_NEAR(top[1], 0.0, 1e-14);
  const auto ball = make_ball({0, 0, 0}, 4.0)->principal_curvatures({1, 1, 1});
  EXPECT_EQ(ball[0], 0.25);
  EXPECT_EQ(ball[1], 0.25);
}

// ---- Measures and bounds ---------------------------------------------------------------------

// volume() against the Monte Carlo fraction of the bounding box with s < 0 (which also fails if
// bounds() cut Ω), within 4 standard deviations.
TEST(AnalyticShapes, VolumeMatchesMonteCarloEstimate) {
  for (const ShapeCase& sc : all_cases()) {
    const AnalyticShape& shape = *sc.shape;
    const BoundingBox b = shape.bounds();
    double box_measure = 1.0;
    for (int k = 0; k < shape.dimension(); ++k) box_measure *= b.max[k] - b.min[k];
    const int n = 400000;
    int hits = 0;
    for (const Vec3& x : random_points(shape, 0.0, n, 18)) hits += shape.query(x).s < 0.0 ? 1 : 0;
    const double frac = static_cast<double>(hits) / n;
    const double sigma = box_measure * std::sqrt(frac * (1.0 - frac) / n);
    EXPECT_NEAR(frac * box_measure, shape.volume(), 4.0 * sigma + 1e-12) << sc.label;
  }
}

// bounds() contains every surface sample and is tight: each face is touched within the cover.
TEST(AnalyticShapes, BoundsAreTight) {
  for (const ShapeCase& sc : all_cases()) {
    const BoundingBox b = sc.shape->bounds();
    Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
    for (const Vec3& y : sc.surface_samples) {
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], y[k]);
        hi[k] = std::max(hi[k], y[k]);
      }
    }
    for (int k = 0; k < 3; ++k) {
      EXPECT_LE(b.min[k], lo[k] + 1e-12) << sc.label;
      EXPECT_GE(b.max[k], hi[k] - 1e-12) << sc.label;
      EXPECT_LE(lo[k] - b.min[k], sc.cover + 1e-12) << sc.label << " axis " << k;
      EXPECT_LE(b.max[k] - hi[k], sc.cover + 1e-12) << sc.label << " axis " << k;
    }
  }
}

// boundary_measure() for the shapes without a library tessellation, against inscribed polygons
// and prisms (the ball, torus and box are checked through their tessellations below).
TEST(AnalyticShapes, BoundaryMeasureMatchesInscribedPolygonLimit) {
  EXPECT_EQ(make_interval(-2.0, 5.0)->boundary_measure(), 2.0);
  EXPECT_DOUBLE_EQ(make_interval(-2.0, 5.0)->volume(), 7.0);
  const double n = 1 << 16;
  const double r = 0.7, h = 0.45;
  const double perimeter = n * 2.0 * r * std::sin(pi / n);
  // Inscribed polygons and prisms fall short by about (π/n)²/6 (perimeter) and (2π/n)²/6 (cap
  // area) relative; (π/n)² bounds both.
  const double rel = (pi / n) * (pi / n);
  EXPECT_NEAR(make_disc({1, 2, 0}, r)->boundary_measure(), perimeter, rel * perimeter);
  EXPECT_GT(make_disc({1, 2, 0}, r)->boundary_measure(), perimeter);
  const double cap = 0.5 * n * r * r * std::sin(2.0 * pi / n);
  const double prism_area = 2.0 * h * perimeter + 2.0 * cap;
  const auto cyl = make_cylinder({0, 0, 0}, {0, 1, 1}, r, h);
  EXPECT_NEAR(cyl->boundary_measure(), prism_area, rel * prism_area);
  EXPECT_NEAR(cyl->volume(), 2.0 * h * cap, rel * 2.0 * h * cap);
  EXPECT_NEAR(make_disc({1, 2, 0}, r)->volume(), cap, rel * cap);
}

// ---- Tessellations ---------------------------------------------------------------------------

namespace {

/// Every directed edge occurs exactly once and its reverse exactly once (closed, consistently
/// oriented 2-manifold), indices are valid and no triangle is degenerate.
void expect_closed_and_consistent(const TriangleMesh& mesh) {
  ASSERT_EQ(mesh.triangle_region.size(), mesh.triangles.size());
  ASSERT_EQ(mesh.region_names, std::vector<std::string>{"surface"});
  std::map<std::pair<int, int>, int> directed;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    ASSERT_EQ(mesh.triangle_region[t], 0);
    for (int k = 0; k < 3; ++k) {
      ASSERT_GE(tri[static_cast<std::size_t>(k)], 0);
      ASSERT_LT(tri[static_cast<std::size_t>(k)], static_cast<int>(mesh.vertices.size()));
      ++directed[{tri[static_cast<std::size_t>(k)], tri[static_cast<std::size_t>((k + 1) % 3)]}];
    }
    ASSERT_GT(triangle_area(mesh, static_cast<int>(t)), 0.0);
  }
  for (const auto& [edge, count] : directed) {
    ASSERT_EQ(count, 1) << "edge " << edge.first << "-" << edge.second;
    const auto reverse = directed.find({edge.second, edge.first});
    ASSERT_TRUE(reverse != directed.end()) << "boundary edge " << edge.first << "-" << edge.second;
    ASSERT_EQ(reverse->second, 1);
  }
}

void expect_vertices_on_surface(const TriangleMesh& mesh, const AnalyticShape& shape, double scale) {
  double worst = 0.0;
  for (const Vec3& v : mesh.vertices) worst = std::max(worst, std::abs(shape.query(v).s));
  EXPECT_LT(worst, 1e-12 * scale);
}

double max_edge_length(const TriangleMesh& mesh) {
  double longest = 0.0;
  for (const auto& tri : mesh.triangles)
    for (int k = 0; k < 3; ++k)
      longest = std::max(longest, norm(mesh.vertices[static_cast<std::size_t>(tri[static_cast<std::size_t>(k)])] -
                                       mesh.vertices[static_cast<std::size_t>(tri[static_cast<std::size_t>((k + 1) % 3)])]));
  return longest;
}

/// Observed orders log(e_i / e_{i+1}) / log(h_i / h_{i+1}) of consecutive resolutions.
std::vector<double> observed_orders(const std::vector<double>& h, const std::vector<double>& e) {
  std::vector<double> orders;
  for (std::size_t i = 0; i + 1 < h.size(); ++i) orders.push_back(std::log(e[i] / e[i + 1]) / std::log(h[i] / h[i + 1]));
  return orders;
}

/// Both consecutive observed orders of the volume and area errors lie in [1.8, 2.2].
void expect_second_order(const std::string& label, const std::vector<double>& h, const std::vector<double>& volume_error,
                         const std::vector<double>& area_error) {
  for (const auto& [what, error] : {std::pair{"volume", &volume_error}, std::pair{"area", &area_error}}) {
    const std::vector<double> orders = observed_orders(h, *error);
    for (std::size_t i = 0; i < orders.size(); ++i) {
      EXPECT_GE(orders[i], 1.8) << label << " " << what;
      EXPECT_LE(orders[i], 2.2) << label << " " << what;
      record(label + "_" + what + "_order_" + std::to_string(i), orders[i]);
    }
    for (std::size_t i = 0; i < h.size(); ++i) {
      record(label + "_" + what + "_error_" + std::to_string(i), (*error)[i]);
      record(label + "_h_" + std::to_string(i), h[i]);
    }
  }
}

}  // namespace

TEST(Tessellations, BallIsClosedOutwardAndOnSphere) {
  const Vec3 c{0.3, -0.2, 0.1};
  const double R = 1.3;
  const auto ball = make_ball(c, R);
  for (int level = 0; level <= 4; ++level) {
    const TriangleMesh mesh = tessellate_ball(c, R, level);
    EXPECT_EQ(mesh.triangles.size(), static_cast<std::size_t>(20) << (2 * level));
    expect_closed_and_consistent(mesh);
    expect_vertices_on_surface(mesh, *ball, R);
    EXPECT_GT(signed_volume(mesh), 0.0);
    // Outward: every triangle's normal points away from the centre.
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      const auto& tri = mesh.triangles[t];
      const Vec3 centroid =
          (1.0 / 3.0) * (mesh.vertices[static_cast<std::size_t>(tri[0])] + mesh.vertices[static_cast<std::size_t>(tri[1])] +
                         mesh.vertices[static_cast<std::size_t>(tri[2])]);
      ASSERT_GT(dot(triangle_area_normal(mesh, static_cast<int>(t)), centroid - c), 0.0);
    }
  }
}

TEST(Tessellations, BallVolumeAndAreaConvergeAtSecondOrder) {
  const Vec3 c{0.3, -0.2, 0.1};
  const double R = 1.3;
  const auto ball = make_ball(c, R);
  std::vector<double> h, volume_error, area_error;
  for (int level = 3; level <= 5; ++level) {
    const TriangleMesh mesh = tessellate_ball(c, R, level);
    h.push_back(max_edge_length(mesh));
    volume_error.push_back(std::abs(signed_volume(mesh) - ball->volume()));
    area_error.push_back(std::abs(surface_area(mesh) - ball->boundary_measure()));
  }
  expect_second_order("ball", h, volume_error, area_error);
  EXPECT_LT(volume_error.back() / ball->volume(), 1e-3);
}

TEST(Tessellations, TorusIsClosedOutwardAndOnSurface) {
  const Vec3 c{0.1, 0.2, 0.3}, axis{1.0, -2.0, 0.5};
  const double R = 1.5, r = 0.4;
  const auto torus = make_torus(c, axis, R, r);
  for (auto [n_major, n_minor] : {std::pair{3, 3}, std::pair{16, 8}, std::pair{40, 17}}) {
    const TriangleMesh mesh = tessellate_torus(c, axis, R, r, n_major, n_minor);
    EXPECT_EQ(mesh.triangles.size(), static_cast<std::size_t>(2 * n_major * n_minor));
    expect_closed_and_consistent(mesh);
    expect_vertices_on_surface(mesh, *torus, r);
    EXPECT_GT(signed_volume(mesh), 0.0);
    // Outward: each triangle's normal agrees with the torus normal at its centroid.
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      const auto& tri = mesh.triangles[t];
      const Vec3 centroid =
          (1.0 / 3.0) * (mesh.vertices[static_cast<std::size_t>(tri[0])] + mesh.vertices[static_cast<std::size_t>(tri[1])] +
                         mesh.vertices[static_cast<std::size_t>(tri[2])]);
      if (n_major >= 16) {
        ASSERT_GT(dot(triangle_area_normal(mesh, static_cast<int>(t)), torus->query(centroid).normal), 0.0);
      }
    }
  }
}

TEST(Tessellations, TorusVolumeAndAreaConvergeAtSecondOrder) {
  const Vec3 c{0.1, 0.2, 0.3}, axis{1.0, -2.0, 0.5};
  const double R = 1.5, r = 0.4;
  const auto torus = make_torus(c, axis, R, r);
  std::vector<double> h, volume_error, area_error;
  for (int refine = 1; refine <= 4; refine *= 2) {
    const TriangleMesh mesh = tessellate_torus(c, axis, R, r, 24 * refine, 8 * refine);
    h.push_back(max_edge_length(mesh));
    volume_error.push_back(std::abs(signed_volume(mesh) - torus->volume()));
    area_error.push_back(std::abs(surface_area(mesh) - torus->boundary_measure()));
  }
  expect_second_order("torus", h, volume_error, area_error);
}

TEST(Tessellations, BoxIsClosedAndExact) {
  const Vec3 lo{-0.5, -0.2, 0.1}, hi{0.7, 0.4, 0.9};
  const auto box = make_box(lo, hi);
  const TriangleMesh mesh = tessellate_box(lo, hi);
  EXPECT_EQ(mesh.triangles.size(), 12u);
  EXPECT_EQ(mesh.vertices.size(), 8u);
  expect_closed_and_consistent(mesh);
  expect_vertices_on_surface(mesh, *box, 1.0);
  EXPECT_NEAR(signed_volume(mesh), box->volume(), 1e-14);
  EXPECT_NEAR(surface_area(mesh), box->boundary_measure(), 1e-14);
  EXPECT_NEAR(box->volume(), 1.2 * 0.6 * 0.8, 1e-15);
  EXPECT_NEAR(box->boundary_measure(), 2.0 * (1.2 * 0.6 + 0.6 * 0.8 + 0.8 * 1.2), 1e-15);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Vec3 centroid = (1.0 / 3.0) * (mesh.vertices[static_cast<std::size_t>(tri[0])] + mesh.vertices[static_cast<std::size_t>(tri[1])] +
                                         mesh.vertices[static_cast<std::size_t>(tri[2])]);
    const Vec3 n = normalized(triangle_area_normal(mesh, static_cast<int>(t)));
    EXPECT_LT(norm(n - box->query(centroid).normal), 1e-14);
  }
}

// ---- Parameter validation --------------------------------------------------------------------

TEST(AnalyticShapes, InvalidParametersThrowParameterError) {
  const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(make_interval(1.0, 1.0), ParameterError);
  EXPECT_THROW(make_interval(2.0, 1.0), ParameterError);
  EXPECT_THROW(make_interval(nan, 1.0), ParameterError);
  EXPECT_THROW(make_interval(0.0, inf), ParameterError);
  EXPECT_THROW(make_disc({0, 0, 0}, 0.0), ParameterError);
  EXPECT_THROW(make_disc({0, 0, 0}, -1.0), ParameterError);
  EXPECT_THROW(make_disc({0, 0, 1}, 1.0), ParameterError);
  EXPECT_THROW(make_disc({nan, 0, 0}, 1.0), ParameterError);
  EXPECT_THROW(make_ball({0, 0, 0}, 0.0), ParameterError);
  EXPECT_THROW(make_ball({0, 0, 0}, nan), ParameterError);
  EXPECT_THROW(make_ball({0, inf, 0}, 1.0), ParameterError);
  EXPECT_THROW(make_box({0, 0, 0}, {1, 0, 1}), ParameterError);
  EXPECT_THROW(make_box({0, 0, 0}, {1, 1, -1}), ParameterError);
  EXPECT_THROW(make_box({0, 0, nan}, {1, 1, 1}), ParameterError);
  EXPECT_THROW(make_cylinder({0, 0, 0}, {0, 0, 0}, 1.0, 1.0), ParameterError);
  EXPECT_THROW(make_cylinder({0, 0, 0}, {0, nan, 1}, 1.0, 1.0), ParameterError);
  EXPECT_THROW(make_cylinder({0, 0, 0}, {0, 0, 1}, 0.0, 1.0), ParameterError);
  EXPECT_THROW(make_cylinder({0, 0, 0}, {0, 0, 1}, 1.0, -1.0), ParameterError);
  EXPECT_THROW(make_cylinder({inf, 0, 0}, {0, 0, 1}, 1.0, 1.0), ParameterError);
  EXPECT_THROW(make_torus({0, 0, 0}, {0, 0, 1}, 1.0, 1.0), ParameterError);
  EXPECT_THROW(make_torus({0, 0, 0}, {0, 0, 1}, 1.0, 2.0), ParameterError);
  EXPECT_THROW(make_torus({0, 0, 0}, {0, 0, 1}, 1.0, 0.0), ParameterError);
  EXPECT_THROW(make_torus({0, 0, 0}, {0, 0, 1}, -1.0, 0.5), ParameterError);
  EXPECT_THROW(make_torus({0, 0, 0}, {0, 0, 0}, 1.0, 0.5), ParameterError);
  EXPECT_THROW(make_torus({0, 0, 0}, {0, 0, 1}, inf, 0.5), ParameterError);
  EXPECT_THROW(tessellate_ball({0, 0, 0}, 1.0, -1), ParameterError);
  EXPECT_THROW(tessellate_ball({0, 0, 0}, 1.0, 11), ParameterError);
  EXPECT_THROW(tessellate_ball({0, 0, 0}, -1.0, 2), ParameterError);
  EXPECT_THROW(tessellate_torus({0, 0, 0}, {0, 0, 1}, 1.0, 0.5, 2, 8), ParameterError);
  EXPECT_THROW(tessellate_torus({0, 0, 0}, {0, 0, 1}, 1.0, 0.5, 8, 2), ParameterError);
  EXPECT_THROW(tessellate_torus({0, 0, 0}, {0, 0, 1}, 0.5, 1.0, 8, 8), ParameterError);
  EXPECT_THROW(tessellate_box({0, 0, 0}, {0, 1, 1}), ParameterError);
  // Messages name the offending value and the fix.
  try {
    make_ball({0, 0, 0}, -1.5);
    FAIL() << "no throw";
  } catch (const ParameterError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("radius = -1.5"), std::string::npos) << what;
    EXPECT_NE(what.find("must be > 0"), std::string::npos) << what;
  }
  try {
    make_torus({0, 0, 0}, {0, 0, 1}, 1.0, 1.25);
    FAIL() << "no throw";
  } catch (const ParameterError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("minor_radius = 1.25"), std::string::npos) << what;
    EXPECT_NE(what.find("minor_radius < major_radius"), std::string::npos) << what;
  }
}

}  // namespace nlgeo
