// Signed distance backends against exact oracles: brute-force point–triangle distances, the
// analytic ball and torus (tessellation error bounds), and closed references for open meshes.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/mesh_io.hpp>
#include <nlgeo/geometry/vdb_band.hpp>
#include <nlgeo/geometry/winding_number.hpp>

#include "tests/test_support.hpp"

namespace nlgeo {
namespace {

std::string mesh_path(const std::string& name) { return nlgeo_test::bundled(name).string(); }

struct BruteForce {
  double distance;
  int triangle;
  double second;  // distance to the closest triangle of a different region (for tie checks)
};

BruteForce brute_force_closest(const TriangleMesh& mesh, const Vec3& x) {
  BruteForce best{1e300, -1, 1e300};
  std::vector<double> per_region(mesh.region_names.size(), 1e300);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const double d = std::sqrt(point_triangle_squared_distance(x, mesh.vertices[static_cast<std::size_t>(tri[0])],
                                                               mesh.vertices[static_cast<std::size_t>(tri[1])],
                                                               mesh.vertices[static_cast<std::size_t>(tri[2])], nullptr));
    if (d < best.distance) best = {d, static_cast<int>(t), 1e300};
    double& r = per_region[static_cast<std::size_t>(mesh.triangle_region[t])];
    r = std::min(r, d);
  }
  const int region = mesh.triangle_region[static_cast<std::size_t>(best.triangle)];
  for (std::size_t r = 0; r < per_region.size(); ++r)
    if (static_cast<int>(r) != region) best.second = std::min(best.second, per_region[r]);
  return best;
}

/// Every k-th active node, so oracles that cost O(#triangles) per point stay affordable.
std::vector<std::size_t> sample_nodes(std::size_t n, std::size_t count) {
  std::vector<std::size_t> out;
  const std::size_t step = std::max<std::size_t>(1, n / count);
  for (std::size_t a = 0; a < n; a += step) out.push_back(a);
  return out;
}

TEST(ExactDistance, AgreesWithBruteForceToRoundOffOnAClosedAndAnOpenMesh) {
  for (const char* name : {"spot.obj", "demosthenes-low-res.obj"}) {
    const TriangleMesh mesh = load_mesh(mesh_path(name));
    const ExactDistance exact(mesh);
    const double h = bounding_box(mesh).max_extent() / 60.0;
    const DistanceBand band = build_distance_band(mesh, {.voxel = h, .half_width = 4.0 * h}, &exact);
    double worst = 0.0;
    for (std::size_t a : sample_nodes(band.active.size(), 600)) {
      const Vec3 x = band.active.position(a);
      const BruteForce bf = brute_force_closest(mesh, x);
      worst = std::max(worst, std::abs(std::abs(band.s[a]) - bf.distance));
      // The closest point lies on the reported triangle, at the reported distance.
      const auto& tri = mesh.triangles[static_cast<std::size_t>(band.triangle[a])];
      const double on_triangle = std::sqrt(point_triangle_squared_distance(x, mesh.vertices[static_cast<std::size_t>(tri[0])],
                                                                           mesh.vertices[static_cast<std::size_t>(tri[1])],
                                                                           mesh.vertices[static_cast<std::size_t>(tri[2])], nullptr));
      EXPECT_NEAR(on_triangle, bf.distance, 1e-12) << name << " node " << a;
      EXPECT_NEAR(norm(x - band.closest[a]), std::abs(band.s[a]), 1e-12);
      EXPECT_NEAR(norm(band.normal[a]), 1.0, 1e-12);
    }
    // Coordinates are O(1): double round-off of a point–triangle distance is ~1e-16.
    EXPECT_LT(worst, 1e-12) << name;
  }
}

TEST(ExactDistance, RegionOfEachNodeIsTheRegionOfItsClosestTriangle) {
  // A ball whose upper and lower halves are two regions.
  TriangleMesh ball = tessellate_ball({0, 0, 0}, 0.5, 3);
  ball.region_names = {"north", "south"};
  for (std::size_t t = 0; t < ball.triangles.size(); ++t) {
    double z = 0.0;
    for (int c : ball.triangles[t]) z += ball.vertices[static_cast<std::size_t>(c)][2];
    ball.triangle_region[t] = z > 0.0 ? 0 : 1;
  }
  const DistanceBand band = build_distance_band(ball, {.voxel = 0.04, .half_width = 0.12});
  std::size_t checked = 0;
  for (std::size_t a : sample_nodes(band.active.size(), 2000)) {
    const BruteForce bf = brute_force_closest(ball, band.active.position(a));
    if (bf.second - bf.distance < 1e-9) continue;  // equidistant from both regions: either is right
    EXPECT_EQ(band.region[a], ball.triangle_region[static_cast<std::size_t>(bf.triangle)]);
    ++checked;
  }
  EXPECT_GT(checked, 1000u);
}

/// Largest sagitta R − dist(centre, face plane) of a ball tessellation: the polyhedron lies
/// between the spheres of radius R − e and R, so |s_mesh − s_ball| ≤ e everywhere.
double ball_chord_error(const TriangleMesh& mesh, const Vec3& centre, double radius, double* circumradius) {
  double e = 0.0, rho = 0.0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Vec3& a = mesh.vertices[static_cast<std::size_t>(tri[0])];
    const Vec3 n = normalized(triangle_area_normal(mesh, static_cast<int>(t)));
    const double plane = dot(a - centre, n);
    e = std::max(e, radius - plane);
    rho = std::max(rho, std::sqrt(std::max(0.0, radius * radius - plane * plane)));
  }
  *circumradius = rho;
  return e;
}

TEST(ExactDistance, MeshedBallIsWithinItsChordErrorAndConvergesAtSecondOrder) {
  const Vec3 c{0.1, -0.2, 0.05};
  const double R = 0.5;
  const auto ball = make_ball(c, R);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vec3> points;
  while (points.size() < 4000) {
    const Vec3 x = c + 0.7 * Vec3{u(rng), u(rng), u(rng)};
    if (std::abs(ball->query(x).s) < 0.15) points.push_back(x);
  }
  double previous_error = 0.0, previous_bound = 0.0;
  for (int level = 2; level <= 5; ++level) {
    const TriangleMesh mesh = tessellate_ball(c, R, level);
    double rho = 0.0;
    const double bound = ball_chord_error(mesh, c, R, &rho);
    const ExactDistance exact(mesh);
    double worst = 0.0, worst_angle = 0.0;
    for (const Vec3& x : points) {
      const SurfacePoint m = exact.query(x), a = ball->query(x);
      worst = std::max(worst, std::abs(m.s - a.s));
      if (std::abs(a.s) > bound) {
        ASSERT_EQ(m.s < 0.0, a.s < 0.0) << "sign at level " << level;
      }
      if (std::abs(a.s) > 2.0 * bound) worst_angle = std::max(worst_angle, std::acos(std::clamp(dot(m.normal, a.normal), -1.0, 1.0)));
    }
    EXPECT_LE(worst, bound + 1e-12) << "level " << level;
    RecordProperty("ball_level" + std::to_string(level),
                   std::to_string(worst) + " <= " + std::to_string(bound) + ", normal angle " + std::to_string(worst_angle));
    // The normal of the polyhedral distance is a face normal or lies between adjacent face
    // normals; each face normal is within asin(ρ/R) of the radial direction over its face.
    EXPECT_LE(worst_angle, 2.0 * std::asin(rho / R)) << "level " << level;
    if (level > 2) {
      EXPECT_NEAR(std::log2(previous_bound / bound), 2.0, 0.15) << "bound order at level " << level;
      EXPECT_GT(std::log2(previous_error / worst), 1.7) << "observed order at level " << level;
    }
    previous_error = worst;
    previous_bound = bound;
  }
}

TEST(ExactDistance, MeshedTorusIsWithinItsInterpolationErrorAndConvergesAtSecondOrder) {
  // Linear interpolation of a surface with principal curvatures ≤ κ_max over triangles of
  // circumradius ρ deviates by at most ½ κ_max ρ² to leading order (the circumradius bound of
  // Waldron 1998 for ½|D²f|); the 1.1 factor covers the higher-order terms at these sizes.
  const Vec3 c{0.0, 0.0, 0.0}, axis{0.0, 1.0, 0.0};
  const double R = 1.0, r = 0.25, kappa_max = 1.0 / r;
  const auto torus = make_torus(c, axis, R, r);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.3, 1.3);
  std::vector<Vec3> points;
  while (points.size() < 4000) {
    const Vec3 x{u(rng), 0.3 * u(rng), u(rng)};
    if (std::abs(torus->query(x).s) < 0.1) points.push_back(x);
  }
  double previous = 0.0, previous_angle = 0.0;
  for (int n : {24, 48, 96}) {
    const TriangleMesh mesh = tessellate_torus(c, axis, R, r, 4 * n, n);
    double rho = 0.0;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      const auto& tri = mesh.triangles[t];
      const Vec3 &a = mesh.vertices[static_cast<std::size_t>(tri[0])], &b = mesh.vertices[static_cast<std::size_t>(tri[1])],
                 &d = mesh.vertices[static_cast<std::size_t>(tri[2])];
      const double la = norm(b - d), lb = norm(a - d), lc = norm(a - b);
      rho = std::max(rho, la * lb * lc / (4.0 * 0.5 * norm(cross(b - a, d - a))));
    }
    const double bound = 1.1 * 0.5 * kappa_max * rho * rho;
    const ExactDistance exact(mesh);
    double worst = 0.0, worst_angle = 0.0;
    for (const Vec3& x : points) {
      const SurfacePoint m = exact.query(x), a = torus->query(x);
      worst = std::max(worst, std::abs(m.s - a.s));
      if (std::abs(a.s) > 2.0 * bound) worst_angle = std::max(worst_angle, std::acos(std::clamp(dot(m.normal, a.normal), -1.0, 1.0)));
    }
    EXPECT_LE(worst, bound) << "n = " << n;
    // A face's normal turns away from the surface normal by at most κ_max ρ across the face; the
    // polyhedral distance's normal lies between adjacent face normals: 2 κ_max ρ bounds it.
    EXPECT_LE(worst_angle, 2.0 * kappa_max * rho) << "n = " << n;
    if (previous_angle > 0.0) {
      EXPECT_GT(std::log2(previous_angle / worst_angle), 0.8) << "normal order at n = " << n;
    }
    previous_angle = worst_angle;
    RecordProperty("torus_n" + std::to_string(n),
                   std::to_string(worst) + " <= " + std::to_string(bound) + ", normal angle " + std::to_string(worst_angle));
    if (previous > 0.0) {
      EXPECT_NEAR(std::log2(previous / worst), 2.0, 0.3) << "n = " << n;
    }
    previous = worst;
  }
}

/// Closes the holes of an open mesh: the boundary edges are split into cycles (a boundary may
/// touch itself at a vertex) and each cycle is capped by a fan around its centroid, giving a
/// watertight reference with the same surface away from the caps.
TriangleMesh cap_holes(const TriangleMesh& open, Vec3* hole_centre, double* hole_radius) {
  std::map<std::pair<int, int>, int> directed;
  for (const auto& t : open.triangles)
    for (int k = 0; k < 3; ++k) ++directed[{t[static_cast<std::size_t>(k)], t[static_cast<std::size_t>((k + 1) % 3)]}];
  std::multimap<int, int> outgoing;  // boundary edges without a reverse twin, by start vertex
  for (const auto& [e, count] : directed)
    if (directed.find({e.second, e.first}) == directed.end()) outgoing.emplace(e.first, e.second);
  TriangleMesh closed = open;
  Vec3 centre{0, 0, 0};
  std::vector<int> boundary_vertices;
  while (!outgoing.empty()) {
    std::vector<std::pair<int, int>> cycle;
    auto it = outgoing.begin();
    const int start = it->first;
    int at = start;
    do {
      it = outgoing.find(at);
      if (it == outgoing.end()) break;  // not a closed walk: leave the rest open
      cycle.emplace_back(it->first, it->second);
      at = it->second;
      outgoing.erase(it);
    } while (at != start);
    Vec3 c{0, 0, 0};
    for (const auto& e : cycle) {
      c = c + open.vertices[static_cast<std::size_t>(e.first)];
      boundary_vertices.push_back(e.first);
    }
    c = (1.0 / static_cast<double>(cycle.size())) * c;
    const int apex = static_cast<int>(closed.vertices.size());
    closed.vertices.push_back(c);
    for (const auto& e : cycle) {  // the cap traverses each boundary edge in reverse
      closed.triangles.push_back({e.second, e.first, apex});
      closed.triangle_region.push_back(0);
    }
  }
  for (int v : boundary_vertices) centre = centre + open.vertices[static_cast<std::size_t>(v)];
  centre = (1.0 / static_cast<double>(boundary_vertices.size())) * centre;
  double radius = 0.0;
  for (int v : boundary_vertices) radius = std::max(radius, norm(open.vertices[static_cast<std::size_t>(v)] - centre));
  *hole_centre = centre;
  *hole_radius = radius;
  return closed;
}

TEST(Sign, OpenMeshesGetTheRightSignAwayFromTheirHoles) {
  for (const char* name : {"sphereWithHole.stl", "demosthenes-low-res.obj"}) {
    const TriangleMesh open = load_mesh(mesh_path(name));
    ASSERT_FALSE(is_closed_and_oriented(open)) << name;
    Vec3 hole{};
    double hole_radius = 0.0;
    const TriangleMesh closed = cap_holes(open, &hole, &hole_radius);
    ASSERT_TRUE(is_closed_and_oriented(closed)) << name;
    const double h = bounding_box(open).max_extent() / 80.0;
    const DistanceBand band = build_distance_band(open, {.voxel = h, .half_width = 4.0 * h});
    EXPECT_EQ(band.sign_method, "winding-number");
    // Only nodes near the hole see the surface as partly enclosing them.
    EXPECT_GT(band.ambiguous_sign_nodes, 0) << name;
    EXPECT_LT(band.ambiguous_sign_nodes, static_cast<std::int64_t>(band.active.size() / 10)) << name;
    RecordProperty(std::string(name) + "_ambiguous_sign_nodes",
                   std::to_string(band.ambiguous_sign_nodes) + " of " + std::to_string(band.active.size()));
    const ExactDistance reference(closed);  // closed: its winding number is the exact indicator
    const DistanceBand closed_band = build_distance_band(closed, {.voxel = h, .half_width = 4.0 * h, .sign = SignSource::winding});
    EXPECT_EQ(closed_band.ambiguous_sign_nodes, 0) << name << " capped";
    std::int64_t compared = 0, wrong = 0;
    for (std::size_t a : sample_nodes(band.active.size(), 20000)) {
      const Vec3 x = band.active.position(a);
      if (norm(x - hole) < 2.0 * hole_radius) continue;  // near the hole the inside is undefined
      if (std::abs(band.s[a]) < 1e-6 * h) continue;
      ++compared;
      wrong += (band.s[a] < 0.0) != reference.inside(x) ? 1 : 0;
    }
    EXPECT_GT(compared, 1000) << name;
    EXPECT_EQ(wrong, 0) << name << ": " << wrong << " of " << compared;
    // OpenVDB's flood-fill sign on the same open mesh, measured for the record.
    const VdbBand flood(open, {.voxel = h, .half_width_voxels = 5.0, .vdb_sign = true, .winding = {}});
    std::int64_t flood_wrong = 0, flood_compared = 0;
    for (std::size_t a : sample_nodes(flood.active().size(), 5000)) {
      const Vec3 x = flood.active().position(a);
      if (norm(x - hole) < 2.0 * hole_radius) continue;
      ++flood_compared;
      flood_wrong += (flood.values()[a] < 0.0) != reference.inside(x) ? 1 : 0;
    }
    RecordProperty(std::string(name) + "_vdb_flood_fill_wrong_fraction",
                   std::to_string(static_cast<double>(flood_wrong) / static_cast<double>(std::max<std::int64_t>(1, flood_compared))));
  }
}

TEST(Sign, ClosedMeshPseudoNormalSignMatchesTheExactWindingNumber) {
  const TriangleMesh mesh = load_mesh(mesh_path("spot.obj"));
  const double h = 0.02;
  const DistanceBand band = build_distance_band(mesh, {.voxel = h, .half_width = 4.0 * h});
  EXPECT_EQ(band.sign_method, "pseudo-normal");
  std::int64_t wrong = 0;
  for (std::size_t a : sample_nodes(band.active.size(), 3000)) {
    if (band.s[a] == 0.0) continue;
    wrong += (band.s[a] < 0.0) != (winding_number_brute_force(mesh, band.active.position(a)) > 0.5) ? 1 : 0;
  }
  EXPECT_EQ(wrong, 0);
  // OpenVDB's sign is wrong for a few nodes within a hundredth of a voxel of Γ; the band counts them.
  RecordProperty("vdb_sign_disagreements", std::to_string(band.vdb_sign_disagreements));
  EXPECT_LT(band.vdb_sign_disagreements, static_cast<std::int64_t>(band.active.size() / 100));
}

TEST(Sign, SelfIntersectingClosedMeshesAreSignedAsTheirUnion) {
  // Two interpenetrating boxes: a point inside B but nearest to A's face inside B is outside A's
  // sheet (the pseudo-normal's answer) yet inside the union (w = 1).
  TriangleMesh mesh = tessellate_box({0, 0, 0}, {1, 1, 1});
  const TriangleMesh b = tessellate_box({0.5, 0.25, 0.25}, {1.5, 0.75, 0.75});
  const int offset = static_cast<int>(mesh.vertices.size());
  mesh.vertices.insert(mesh.vertices.end(), b.vertices.begin(), b.vertices.end());
  for (const auto& t : b.triangles) {
    mesh.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
    mesh.triangle_region.push_back(0);
  }
  ASSERT_TRUE(is_closed_and_oriented(mesh));
  const double h = 1.0 / 32.0;
  const DistanceBand band = build_distance_band(mesh, {.voxel = h, .half_width = 4.0 * h});
  EXPECT_EQ(band.sign_method, "pseudo-normal");
  std::int64_t overlap_nodes = 0;
  for (std::size_t a = 0; a < band.active.size(); ++a) {
    const Vec3 x = band.active.position(a);
    const bool in_a = x[0] > 0 && x[0] < 1 && x[1] > 0 && x[1] < 1 && x[2] > 0 && x[2] < 1;
    const bool in_b = x[0] > 0.5 && x[0] < 1.5 && x[1] > 0.25 && x[1] < 0.75 && x[2] > 0.25 && x[2] < 0.75;
    if (std::abs(band.s[a]) < 1e-12) continue;  // on a face
    EXPECT_EQ(band.s[a] < 0.0, in_a || in_b) << "node at " << x[0] << " " << x[1] << " " << x[2];
    overlap_nodes += (in_a != in_b) && std::abs(x[0] - 1.0) < 4.0 * h ? 1 : 0;
  }
  EXPECT_GT(overlap_nodes, 100);
  EXPECT_GT(band.winding_arbitrated_nodes, 0);
}

TEST(DistanceBand, CoversTheRequestedWidthAndKnowsInsideOutsideEverywhere) {
  const TriangleMesh mesh = load_mesh(mesh_path("bob_small.ply"));
  const ExactDistance exact(mesh);
  const double h = 0.04, width = 0.15;
  const DistanceBand band = build_distance_band(mesh, {.voxel = h, .half_width = width}, &exact);
  const UniformGrid& g = band.active.grid;
  std::int64_t inactive_checked = 0;
  for (std::int64_t i = 0; i < g.node_count(); i += 3) {
    const Coord c = g.coord(i);
    const Vec3 x = g.position(c);
    const double d = exact.unsigned_distance(x, nullptr, nullptr);
    if (d < width) {
      EXPECT_GE(band.active.find(c), 0) << "node at distance " << d << " missing from the band";
    } else if (band.active.find(c) < 0) {
      ++inactive_checked;
      EXPECT_EQ(band.vdb->sign_at(c) < 0.0, exact.inside(x)) << "tile sign at distance " << d;
    }
  }
  EXPECT_GT(inactive_checked, 100);
}

// OpenVDB's clean-up of "intersecting" voxels took the voxels between two parts closer than a
// voxel for debris of a self-intersection: at h = 0.031, with the parts 0.02 apart, the band lost
// them and the nodes beside the gap, which then read "far inside".
TEST(DistanceBand, KeepsEveryNodeBetweenTwoPartsCloserThanAVoxel) {
  const TriangleMesh mesh =
      nlgeo_test::merge({tessellate_box({-0.91, -0.4, -0.4}, {-0.01, 0.4, 0.4}), tessellate_box({0.01, -0.4, -0.4}, {0.91, 0.4, 0.4})});
  const ExactDistance exact(mesh);
  const double h = 0.03125;
  for (const double width : {6.0 * h, 8.0 * h}) {
    const DistanceBand band = build_distance_band(mesh, {.voxel = h, .half_width = width}, &exact);
    const UniformGrid& g = band.active.grid;
    std::int64_t near = 0, missing = 0, wrong = 0;
    for (std::int64_t i = 0; i < g.node_count(); ++i) {
      const Coord c = g.coord(i);
      const Vec3 x = g.position(c);
      const double d = exact.unsigned_distance(x, nullptr, nullptr);
      if (!(d < width - 1e-9)) continue;
      ++near;
      const std::int64_t a = band.active.find(c);
      if (a < 0) {
        ++missing;
        continue;
      }
      const double s = exact.inside(x) ? -d : d;
      wrong += std::abs(band.s[static_cast<std::size_t>(a)] - s) > 1e-12 ? 1 : 0;
    }
    EXPECT_GT(near, 50000);
    EXPECT_EQ(missing, 0) << "band half width " << width;
    EXPECT_EQ(wrong, 0) << "band half width " << width;
  }
}

TEST(DistanceBand, OpenVdbValuesAreWithinAVoxelOfTheExactDistances) {
  // The measurement: OpenVDB's narrow-band values are not exact; the band reports how far.
  const TriangleMesh mesh = load_mesh(mesh_path("spot.obj"));
  const double h = 0.02;
  const DistanceBand band = build_distance_band(mesh, {.voxel = h, .half_width = 4.0 * h});
  RecordProperty("vdb_error_mean_voxels", std::to_string(band.vdb_error_mean_voxels));
  RecordProperty("vdb_error_max_voxels", std::to_string(band.vdb_error_max_voxels));
  EXPECT_LT(band.vdb_error_mean_voxels, 0.05);
  EXPECT_LT(band.vdb_error_max_voxels, 1.0);
  EXPECT_GT(band.vdb_error_max_voxels, 0.0);  // if this ever reads 0, the comparison is not running
  const DistanceBand vdb = build_distance_band(mesh, {.voxel = h, .half_width = 4.0 * h, .backend = DistanceBackend::vdb});
  ASSERT_EQ(vdb.active.nodes, band.active.nodes);
  double worst_normal = 0.0;
  for (std::size_t a = 0; a < band.active.size(); ++a) {
    EXPECT_LT(std::abs(vdb.s[a] - band.s[a]), h);
    if (std::abs(band.s[a]) < 2.0 * h && std::abs(band.s[a]) > 0.5 * h)
      worst_normal = std::max(worst_normal, norm(vdb.normal[a] - band.normal[a]));
  }
  RecordProperty("vdb_normal_error_max", std::to_string(worst_normal));
}

TEST(DistanceBand, OneAndTwoThreadsGiveIdenticalResults) {
  // An open mesh (winding-number sign) and a closed one (pseudo-normal sign), both backends.
  for (const char* name : {"demosthenes-low-res.obj", "spot.obj"}) {
    const TriangleMesh mesh = load_mesh(mesh_path(name));
    const double h = bounding_box(mesh).max_extent() / 50.0;
    for (DistanceBackend backend : {DistanceBackend::exact, DistanceBackend::vdb}) {
      auto run = [&](int threads) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
        return build_distance_band(mesh, {.voxel = h, .half_width = 4.0 * h, .backend = backend});
      };
      const DistanceBand one = run(1), two = run(2);
      ASSERT_EQ(one.active.nodes, two.active.nodes) << name;
      EXPECT_EQ(one.s, two.s) << name;
      EXPECT_EQ(one.normal, two.normal) << name;
      EXPECT_EQ(one.closest, two.closest) << name;
      EXPECT_EQ(one.triangle, two.triangle) << name;
      EXPECT_EQ(one.vdb_sign_disagreements, two.vdb_sign_disagreements) << name;
    }
  }
}

TEST(DistanceBand, PartsFarFromTheOriginKeepTheirAccuracy) {
  // OpenVDB takes float coordinates: a part at 1e4 would lose ~1e-3 to rounding. The band is
  // built on the mesh moved by whole voxels to the origin, so a translated part (by a multiple of
  // h, same lattice) gets the same band to round-off.
  const double h = 0.0625;
  const TriangleMesh mesh = load_mesh(mesh_path("bob_small.ply"));
  const TriangleMesh far = load_mesh(mesh_path("bob_small.ply"), {.scale = 1.0, .translate = {12345.0, -6789.0, 1000.0}, .weld = true});
  for (DistanceBackend backend : {DistanceBackend::exact, DistanceBackend::vdb}) {
    const DistanceBand a = build_distance_band(mesh, {.voxel = h, .half_width = 3.0 * h, .backend = backend});
    const DistanceBand b = build_distance_band(far, {.voxel = h, .half_width = 3.0 * h, .backend = backend});
    ASSERT_EQ(a.active.size(), b.active.size());
    EXPECT_EQ(a.active.grid.dims, b.active.grid.dims);
    EXPECT_NEAR(b.active.grid.origin[0] - a.active.grid.origin[0], 12345.0, 1e-9);
    const double tolerance = backend == DistanceBackend::exact ? 1e-9 : 1e-5 * h;
    for (std::size_t i = 0; i < a.active.size(); ++i) ASSERT_NEAR(a.s[i], b.s[i], tolerance) << "node " << i;
  }
}

TEST(DistanceBand, RejectsVoxelsThatCannotWork) {
  const TriangleMesh mesh = load_mesh(mesh_path("bob_small.ply"));
  EXPECT_THROW(build_distance_band(mesh, {.voxel = 0.0, .half_width = 0.1}), ParameterError);
  EXPECT_THROW(build_distance_band(mesh, {.voxel = -0.1, .half_width = 0.1}), ParameterError);
  EXPECT_THROW(build_distance_band(mesh, {.voxel = 5.0, .half_width = 10.0}), ParameterError);   // larger than the mesh
  EXPECT_THROW(build_distance_band(mesh, {.voxel = 1e-7, .half_width = 1e-6}), ParameterError);  // billions of voxels
  EXPECT_THROW(build_distance_band(mesh, {.voxel = 0.05, .half_width = 0.0}), ParameterError);
}

}  // namespace
}  // namespace nlgeo
