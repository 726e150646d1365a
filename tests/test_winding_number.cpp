// Tests of the generalised winding number: the exact sum against analytic values on closed meshes,
// the hierarchical evaluation against the exact sum (the brute-force oracle), and the properties the
// sign test relies on for open meshes and polygon soup.
//
// Meshes, by property:
//   icosphere      closed, genus 0, outward (subdivided icosahedron projected to the sphere)
//   torus          closed, genus 1, outward (parametric grid)
//   open sphere    icosphere with the cap z > 0.8 R removed (one hole of radius 0.6 R)
//   open torus     torus with the triangles at z > 0.5 r removed (a slot around the top)
//   soup           any of the above with three private vertices per triangle
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <thread>
#include <utility>
#include <vector>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>
#include <nlgeo/geometry/winding_number.hpp>

namespace nlgeo {
namespace {

constexpr double kPi = 3.14159265358979323846;

TriangleMesh with_single_region(TriangleMesh mesh) {
  mesh.region_names = {"surface"};
  mesh.triangle_region.assign(mesh.triangles.size(), 0);
  return mesh;
}

/// Icosphere of the given radius about the origin: 20 · 4^subdivisions triangles, outward.
TriangleMesh icosphere(int subdivisions, double radius) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  TriangleMesh mesh;
  mesh.vertices = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                   {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
  mesh.triangles = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                    {3, 9, 4},  {3, 4, 2}, {3, 2, 6}, {3, 6, 8},  {3, 8, 9},   {4, 9, 5}, {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& v : mesh.vertices) v = normalized(v);
  for (int level = 0; level < subdivisions; ++level) {
    std::map<std::pair<int, int>, int> midpoint;
    auto middle = [&](int i, int j) {
      const auto key = std::minmax(i, j);
      auto [it, inserted] = midpoint.emplace(key, static_cast<int>(mesh.vertices.size()));
      if (inserted) {
        mesh.vertices.push_back(normalized(mesh.vertices[static_cast<std::size_t>(i)] + mesh.vertices[static_cast<std::size_t>(j)]));
      }
      return it->second;
    };
    std::vector<std::array<int, 3>> finer;
    for (const auto& [a, b, c] : mesh.triangles) {
      const int ab = middle(a, b), bc = middle(b, c), ca = middle(c, a);
      finer.push_back({a, ab, ca});
      finer.push_back({b, bc, ab});
      finer.push_back({c, ca, bc});
      finer.push_back({ab, bc, ca});
    }
    mesh.triangles = std::move(finer);
  }
  for (auto& v : mesh.vertices) v = radius * v;
  return with_single_region(std::move(mesh));
}

/// Torus about the z axis: centre-line radius `major`, tube radius `minor`, 2 · nu · nv triangles.
TriangleMesh torus(double major, double minor, int nu, int nv) {
  TriangleMesh mesh;
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      const double u = 2.0 * kPi * i / nu, v = 2.0 * kPi * j / nv;
      mesh.vertices.push_back(
          {(major + minor * std::cos(v)) * std::cos(u), (major + minor * std::cos(v)) * std::sin(u), minor * std::sin(v)});
    }
  }
  auto id = [&](int i, int j) { return (i % nu) * nv + (j % nv); };
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      // ∂/∂u × ∂/∂v points away from the tube axis, so (u, v)-counter-clockwise is outward.
      mesh.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      mesh.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return with_single_region(std::move(mesh));
}

/// The mesh without the triangles whose centroid has z > height (punches a hole).
TriangleMesh without_cap(const TriangleMesh& mesh, double height) {
  TriangleMesh out;
  out.vertices = mesh.vertices;
  for (const auto& tri : mesh.triangles) {
    double z = 0.0;
    for (int c : tri) z += mesh.vertices[static_cast<std::size_t>(c)][2] / 3.0;
    if (z <= height) out.triangles.push_back(tri);
  }
  return with_single_region(std::move(out));
}

/// The same triangles with three private vertices each (no shared vertices).
TriangleMesh as_soup(const TriangleMesh& mesh) {
  TriangleMesh out;
  for (const auto& tri : mesh.triangles) {
    const int first = static_cast<int>(out.vertices.size());
    for (int c : tri) out.vertices.push_back(mesh.vertices[static_cast<std::size_t>(c)]);
    out.triangles.push_back({first, first + 1, first + 2});
  }
  return with_single_region(std::move(out));
}

TriangleMesh reversed(TriangleMesh mesh) {
  for (auto& tri : mesh.triangles) std::swap(tri[1], tri[2]);
  return mesh;
}

double distance_to_mesh(const TriangleMesh& mesh, const Vec3& q) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& tri : mesh.triangles) {
    best = std::min(best, point_triangle_squared_distance(q, mesh.vertices[static_cast<std::size_t>(tri[0])],
                                                          mesh.vertices[static_cast<std::size_t>(tri[1])],
                                                          mesh.vertices[static_cast<std::size_t>(tri[2])], nullptr));
  }
  return std::sqrt(best);
}

/// `count` points uniform in the mesh's bounding box grown by `margin` on each side (fixed seed).
std::vector<Vec3> points_around(const TriangleMesh& mesh, int count, double margin, unsigned seed) {
  const BoundingBox box = bounding_box(mesh);
  std::mt19937_64 rng(seed);
  std::vector<Vec3> points;
  for (int i = 0; i < count; ++i) {
    Vec3 p;
    for (std::size_t k = 0; k < 3; ++k) {
      std::uniform_real_distribution<double> coordinate(box.min[k] - margin, box.max[k] + margin);
      p[k] = coordinate(rng);
    }
    points.push_back(p);
  }
  return points;
}

/// `count` points uniform in direction with radius uniform in [inner, outer] (fixed seed).
std::vector<Vec3> points_in_shell(int count, double inner, double outer, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gaussian(0.0, 1.0);
  std::uniform_real_distribution<double> radius(inner, outer);
  std::vector<Vec3> points;
  for (int i = 0; i < count; ++i) {
    const Vec3 direction = normalized(Vec3{gaussian(rng), gaussian(rng), gaussian(rng)});
    points.push_back(radius(rng) * direction);
  }
  return points;
}

double max_fast_error(const TriangleMesh& mesh, const std::vector<Vec3>& points, const std::vector<double>& exact,
                      WindingNumberOptions options) {
  const WindingNumber fast(mesh, options);
  double worst = 0.0;
  for (std::size_t i = 0; i < points.size(); ++i) worst = std::max(worst, std::abs(fast(points[i]) - exact[i]));
  return worst;
}

bool same_bits(double x, double y) { return std::memcmp(&x, &y, sizeof(double)) == 0; }

TEST(WindingNumber, TestMeshesAreClosedAndOutward) {
  // Guards the generators: a wrong orientation would turn every later "inside" into "outside".
  const TriangleMesh sphere = icosphere(3, 1.0);
  EXPECT_EQ(sphere.triangles.size(), 1280u);
  EXPECT_NEAR(signed_volume(sphere), 4.0 / 3.0 * kPi, 0.02 * 4.0 / 3.0 * kPi);  // inscribed: ~1 % small
  const TriangleMesh ring = torus(1.0, 0.35, 48, 24);
  EXPECT_NEAR(signed_volume(ring), 2.0 * kPi * kPi * 0.35 * 0.35, 0.02 * 2.0 * kPi * kPi * 0.35 * 0.35);
}

TEST(WindingNumber, BruteForceIsOneInsideAndZeroOutsideClosedMeshes) {
  const TriangleMesh sphere = icosphere(3, 1.0);
  for (const Vec3& q : points_in_shell(200, 0.0, 0.9, 1)) EXPECT_NEAR(winding_number_brute_force(sphere, q), 1.0, 1e-10);
  for (const Vec3& q : points_in_shell(200, 1.1, 4.0, 2)) EXPECT_NEAR(winding_number_brute_force(sphere, q), 0.0, 1e-10);

  const TriangleMesh ring = torus(1.0, 0.35, 48, 24);
  int inside_count = 0, outside_count = 0;
  for (const Vec3& q : points_around(ring, 400, 0.3, 3)) {
    // Signed distance to the analytic torus; the mesh is within ~0.01 of it.
    const double tube = std::hypot(std::hypot(q[0], q[1]) - 1.0, q[2]) - 0.35;
    if (std::abs(tube) < 0.03) continue;
    const bool in = tube < 0.0;
    (in ? inside_count : outside_count)++;
    EXPECT_NEAR(winding_number_brute_force(ring, q), in ? 1.0 : 0.0, 1e-10) << q[0] << " " << q[1] << " " << q[2];
  }
  EXPECT_GT(inside_count, 20);
  EXPECT_GT(outside_count, 100);
}

TEST(WindingNumber, FastMatchesBruteForceOnClosedAndOpenMeshes) {
  const TriangleMesh sphere = icosphere(4, 1.0);  // 5120 triangles
  const TriangleMesh ring = torus(1.0, 0.35, 64, 32);
  const std::vector<std::pair<const char*, TriangleMesh>> meshes = {
      {"sphere", sphere},
      {"torus", ring},
      {"open sphere", without_cap(sphere, 0.8)},
      {"open torus", without_cap(ring, 0.5 * 0.35)},
  };
  for (const auto& [name, mesh] : meshes) {
    const WindingNumber fast(mesh);
    const std::vector<Vec3> points = points_around(mesh, 2000, 0.3, 11);
    const double size = bounding_box(mesh).diagonal();
    double worst = 0.0;
    int compared = 0;
    for (const Vec3& q : points) {
      const double exact = winding_number_brute_force(mesh, q);
      const double approx = fast(q);
      ASSERT_TRUE(std::isfinite(approx));
      worst = std::max(worst, std::abs(approx - exact));
      // Away from the surface, and (for open meshes) away from w = 1/2 across a hole, the sign is
      // the quantity callers use: it must not change.
      if (distance_to_mesh(mesh, q) > 0.01 * size && std::abs(exact - 0.5) > 0.01) {
        ++compared;
        EXPECT_EQ(fast.inside(q), exact > 0.5) << name << " at " << q[0] << " " << q[1] << " " << q[2];
      }
    }
    std::cout << "[ info     ] " << name << " (" << mesh.triangles.size() << " triangles): max |fast - exact| = " << worst << " over "
              << points.size() << " points; sign compared at " << compared << "\n";
    EXPECT_LT(worst, 1e-2) << name;
    EXPECT_GT(compared, 1500) << name;
  }
}

TEST(WindingNumber, ErrorShrinksWithBetaAndExpansionOrderAndVanishesForInfiniteBeta) {
  const TriangleMesh mesh = without_cap(torus(1.0, 0.35, 64, 32), 0.2);
  const std::vector<Vec3> points = points_around(mesh, 1000, 0.3, 21);
  std::vector<double> exact;
  for (const Vec3& q : points) exact.push_back(winding_number_brute_force(mesh, q));

  const double order1 = max_fast_error(mesh, points, exact, {.beta = 2.0, .expansion_order = 1});
  const double order2 = max_fast_error(mesh, points, exact, {.beta = 2.0, .expansion_order = 2});
  const double order3 = max_fast_error(mesh, points, exact, {.beta = 2.0, .expansion_order = 3});
  const double order1_wide = max_fast_error(mesh, points, exact, {.beta = 4.0, .expansion_order = 1});
  const double order3_wide = max_fast_error(mesh, points, exact, {.beta = 4.0, .expansion_order = 3});
  const double tiny_leaves = max_fast_error(mesh, points, exact, {.beta = 2.0, .leaf_size = 1});
  const double big_leaves = max_fast_error(mesh, points, exact, {.beta = 2.0, .leaf_size = 64});
  const double never = max_fast_error(mesh, points, exact, {.beta = std::numeric_limits<double>::infinity()});
  std::cout << "[ info     ] open torus max error at beta 2: order 1 = " << order1 << ", order 2 = " << order2 << ", order 3 = " << order3
            << "; beta 4: order 1 = " << order1_wide << ", order 3 = " << order3_wide << "; leaf 1 = " << tiny_leaves
            << ", leaf 64 = " << big_leaves << "; beta inf = " << never << "\n";
  EXPECT_LT(order2, order1);
  EXPECT_LT(order3, 0.25 * order2);
  EXPECT_LT(order1_wide, 0.25 * order1);
  EXPECT_LT(order3_wide, 0.1 * order3);
  EXPECT_LT(tiny_leaves, 1e-2);
  EXPECT_LT(big_leaves, 1e-2);
  EXPECT_LT(never, 1e-12);
}

TEST(WindingNumber, OpenSphereClassifiesInsideAwayFromHole) {
  // The cap z > 0.8 removes a hole of radius 0.6; seen from the centre it subtends 1/10 of the
  // sphere, so w(0) = 0.9 exactly (up to the polyhedral approximation).
  const TriangleMesh open = without_cap(icosphere(4, 1.0), 0.8);
  const WindingNumber fast(open);
  EXPECT_NEAR(winding_number_brute_force(open, {0.0, 0.0, 0.0}), 0.9, 5e-3);
  int inside_count = 0;
  for (const Vec3& q : points_in_shell(1000, 0.0, 0.7, 31)) {
    if (q[2] > 0.3) continue;
    ++inside_count;
    EXPECT_TRUE(fast.inside(q)) << q[0] << " " << q[1] << " " << q[2];
    EXPECT_GT(winding_number_brute_force(open, q), 0.5);
  }
  EXPECT_GT(inside_count, 500);
  for (const Vec3& q : points_in_shell(1000, 1.2, 3.0, 32)) {
    EXPECT_FALSE(fast.inside(q)) << q[0] << " " << q[1] << " " << q[2];
    EXPECT_LT(winding_number_brute_force(open, q), 0.5);
  }
}

TEST(WindingNumber, ReversingOrientationNegatesValue) {
  const TriangleMesh open = without_cap(icosphere(3, 1.0), 0.5);
  const TriangleMesh flipped = reversed(open);
  const WindingNumber fast(open), fast_flipped(flipped);
  for (const Vec3& q : points_around(open, 500, 0.5, 41)) {
    EXPECT_NEAR(winding_number_brute_force(flipped, q), -winding_number_brute_force(open, q), 1e-12);
    EXPECT_NEAR(fast_flipped(q), -fast(q), 1e-12);
  }
}

TEST(WindingNumber, TriangleSoupGivesSameValueAsIndexedMesh) {
  for (const TriangleMesh& mesh : {without_cap(icosphere(3, 1.0), 0.6), torus(1.0, 0.35, 32, 16)}) {
    const TriangleMesh soup = as_soup(mesh);
    ASSERT_EQ(soup.vertices.size(), 3 * mesh.triangles.size());
    const WindingNumber fast(mesh), fast_soup(soup);
    for (const Vec3& q : points_around(mesh, 500, 0.3, 51)) {
      EXPECT_NEAR(winding_number_brute_force(soup, q), winding_number_brute_force(mesh, q), 1e-12);
      EXPECT_NEAR(fast_soup(q), fast(q), 1e-12);
    }
  }
}

TEST(WindingNumber, ZeroAreaTrianglesChangeNothingAndGiveNoNaN) {
  const TriangleMesh mesh = icosphere(3, 1.0);
  TriangleMesh degenerate = mesh;
  const int n = static_cast<int>(degenerate.vertices.size());
  // Exactly collinear corners on the x axis, inside the sphere; q = (0.1, 0, 0) lies on them, where
  // the solid-angle formula has det = 0 and a denominator of either sign (i.e. Ω = 0 or 2π).
  degenerate.vertices.push_back({0.0, 0.0, 0.0});
  degenerate.vertices.push_back({0.25, 0.0, 0.0});
  degenerate.vertices.push_back({0.5, 0.0, 0.0});
  degenerate.triangles.push_back({n, n + 1, n + 2});
  degenerate.triangles.push_back({n + 2, n, n + 1});
  degenerate.triangles.push_back({0, 0, 5});  // repeated corner, on the surface
  degenerate.triangles.push_back({7, 7, 7});  // a point
  degenerate.triangles.push_back({n, n, n + 2});
  degenerate = with_single_region(std::move(degenerate));

  const WindingNumber fast(mesh), fast_degenerate(degenerate);
  std::vector<Vec3> points = points_around(mesh, 300, 0.3, 61);
  points.push_back({0.1, 0.0, 0.0});
  points.push_back({0.25, 0.0, 0.0});
  points.push_back({0.0, 0.0, 0.0});
  points.push_back(mesh.vertices[0]);
  for (const Vec3& q : points) {
    const double exact = winding_number_brute_force(degenerate, q);
    const double approx = fast_degenerate(q);
    ASSERT_TRUE(std::isfinite(exact));
    ASSERT_TRUE(std::isfinite(approx));
    EXPECT_EQ(exact, winding_number_brute_force(mesh, q));
    EXPECT_EQ(approx, fast(q));
  }
  EXPECT_NEAR(winding_number_brute_force(degenerate, {0.1, 0.0, 0.0}), 1.0, 1e-10);

  // A mesh of nothing but zero-area triangles is valid input and has w = 0 everywhere.
  TriangleMesh only_degenerate;
  only_degenerate.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  only_degenerate.triangles = {{0, 1, 2}, {1, 1, 2}};
  EXPECT_EQ(WindingNumber(only_degenerate)({0.5, 0.0, 0.0}), 0.0);
  EXPECT_EQ(winding_number_brute_force(only_degenerate, {0.5, 0.0, 0.0}), 0.0);
}

TEST(WindingNumber, QueriesOnTheSurfaceAreFinite) {
  const TriangleMesh mesh = without_cap(torus(1.0, 0.35, 32, 16), 0.2);
  const WindingNumber fast(mesh);
  std::vector<Vec3> points = mesh.vertices;  // corners, including the hole's rim
  for (const auto& tri : mesh.triangles) {
    const Vec3& a = mesh.vertices[static_cast<std::size_t>(tri[0])];
    const Vec3& b = mesh.vertices[static_cast<std::size_t>(tri[1])];
    const Vec3& c = mesh.vertices[static_cast<std::size_t>(tri[2])];
    points.push_back(0.5 * (a + b));              // edge midpoint
    points.push_back((1.0 / 3.0) * (a + b + c));  // face centroid
  }
  for (const Vec3& q : points) {
    ASSERT_TRUE(std::isfinite(fast(q)));
    ASSERT_TRUE(std::isfinite(winding_number_brute_force(mesh, q)));
  }
}

TEST(WindingNumber, SameBitsFromOneAndTwoThreadsAndFromTwoBuilds) {
  const TriangleMesh mesh = without_cap(icosphere(4, 1.0), 0.7);
  const WindingNumber fast(mesh);
  const std::vector<Vec3> points = points_around(mesh, 2000, 0.3, 71);

  std::vector<double> serial(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) serial[i] = fast(points[i]);

  std::vector<double> parallel(points.size());
  auto work = [&](std::size_t first) {
    for (std::size_t i = first; i < points.size(); i += 2) parallel[i] = fast(points[i]);
  };
  std::thread other(work, std::size_t{1});
  work(0);
  other.join();

  const WindingNumber rebuilt(mesh);
  for (std::size_t i = 0; i < points.size(); ++i) {
    EXPECT_TRUE(same_bits(serial[i], parallel[i])) << i;
    EXPECT_TRUE(same_bits(serial[i], rebuilt(points[i]))) << i;
  }
}

TEST(WindingNumber, RejectsInvalidMeshesAndOptions) {
  const TriangleMesh good = icosphere(1, 1.0);
  EXPECT_THROW(WindingNumber(TriangleMesh{}), InputError);
  EXPECT_THROW(winding_number_brute_force(TriangleMesh{}, {0, 0, 0}), InputError);

  TriangleMesh bad_index = good;
  bad_index.triangles[3][1] = static_cast<int>(good.vertices.size());
  EXPECT_THROW(WindingNumber{bad_index}, InputError);
  EXPECT_THROW(winding_number_brute_force(bad_index, {0, 0, 0}), InputError);
  bad_index.triangles[3][1] = -1;
  EXPECT_THROW(WindingNumber{bad_index}, InputError);

  TriangleMesh bad_vertex = good;
  bad_vertex.vertices[2][0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(WindingNumber{bad_vertex}, InputError);
  EXPECT_THROW(winding_number_brute_force(bad_vertex, {0, 0, 0}), InputError);

  EXPECT_THROW(WindingNumber(good, {.beta = 1.0}), ParameterError);
  EXPECT_THROW(WindingNumber(good, {.beta = std::numeric_limits<double>::quiet_NaN()}), ParameterError);
  EXPECT_THROW(WindingNumber(good, {.leaf_size = 0}), ParameterError);
  EXPECT_THROW(WindingNumber(good, {.expansion_order = 0}), ParameterError);
  EXPECT_THROW(WindingNumber(good, {.expansion_order = 4}), ParameterError);
  EXPECT_NO_THROW(WindingNumber(good, {.beta = 1.5, .leaf_size = 1, .expansion_order = 1}));
}

TEST(WindingNumber, ReportsQueryRateAndAgreesWithBruteForceNearA20kTriangleSphere) {
  // Not a timed test: it prints the rates so the speed-up is visible, and checks the sign on the
  // brute-force sample, all points within ±10 % of the surface (the narrow band callers query).
  using Clock = std::chrono::steady_clock;
  const TriangleMesh sphere = icosphere(5, 1.0);  // 20480 triangles
  const auto build_start = Clock::now();
  const WindingNumber fast(sphere);
  const double build_seconds = std::chrono::duration<double>(Clock::now() - build_start).count();

  const std::vector<Vec3> many = points_in_shell(100000, 0.9, 1.1, 81);
  const auto fast_start = Clock::now();
  double checksum = 0.0;
  for (const Vec3& q : many) checksum += fast(q);
  const double fast_seconds = std::chrono::duration<double>(Clock::now() - fast_start).count();

  const std::vector<Vec3> few(many.begin(), many.begin() + 1000);
  std::vector<double> exact;
  const auto brute_start = Clock::now();
  for (const Vec3& q : few) exact.push_back(winding_number_brute_force(sphere, q));
  const double brute_seconds = std::chrono::duration<double>(Clock::now() - brute_start).count();

  const double fast_rate = static_cast<double>(many.size()) / fast_seconds;
  const double brute_rate = static_cast<double>(few.size()) / brute_seconds;
  std::cout << "[ info     ] 20480-triangle sphere: build " << build_seconds << " s; fast " << fast_rate
            << " points/s (1e5 points); brute force " << brute_rate << " points/s (1e3 points); speed-up " << fast_rate / brute_rate
            << "x\n";

  double worst = 0.0;
  for (std::size_t i = 0; i < few.size(); ++i) {
    worst = std::max(worst, std::abs(fast(few[i]) - exact[i]));
    EXPECT_EQ(fast.inside(few[i]), exact[i] > 0.5) << i;
  }
  std::cout << "[ info     ] max |fast - exact| on the band sample = " << worst << "\n";
  EXPECT_LT(worst, 1e-2);
  EXPECT_TRUE(std::isfinite(checksum));
}

TEST(BuriedTriangles, AreTheFacesOfOnePartInsideAnotherAndNoCrossingFace) {
  // Cube A = [0, 1]^3 and a bar B = [0.5, 1.5] x [0.25, 0.75]^2 overlapping it: B's face x = 0.5
  // lies inside A (2 triangles, buried); A's face x = 1 crosses B (corners outside B: kept); every
  // other face of either part is on the union's boundary.
  TriangleMesh a = tessellate_box({0.0, 0.0, 0.0}, {1.0, 1.0, 1.0});
  const TriangleMesh b = tessellate_box({0.5, 0.25, 0.25}, {1.5, 0.75, 0.75});
  const int offset = static_cast<int>(a.vertices.size());
  for (const Vec3& v : b.vertices) a.vertices.push_back(v);
  for (const auto& t : b.triangles) {
    a.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
    a.triangle_region.push_back(0);
  }
  const std::vector<int> buried = buried_triangles(a, WindingNumber(a));
  ASSERT_EQ(buried.size(), 2U);
  for (int t : buried) {
    EXPECT_GE(t, 12);  // a triangle of B
    for (int k = 0; k < 3; ++k)
      EXPECT_DOUBLE_EQ(a.vertices[static_cast<std::size_t>(a.triangles[static_cast<std::size_t>(t)][static_cast<std::size_t>(k)])][0], 0.5);
  }
  EXPECT_TRUE(buried_triangles(b, WindingNumber(b)).empty());  // a closed part alone buries nothing
}

}  // namespace
}  // namespace nlgeo
