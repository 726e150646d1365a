// Tests of check_mesh, repair_mesh and consistent_orientation.
//
// Oracles: the published properties of the bundled meshes (data/meshes/README.md: boundary,
// non-manifold and winding-conflict edge counts after merging bit-identical vertices, components,
// degenerate triangles, genus, volumes), brute-force recomputation in this file (area, volume about
// a different origin, Euler characteristic, edge-by-edge conflict counts), analytic shapes (the
// icosphere lies between the ball of its smallest face-plane distance and the ball itself), and
// constructed defects whose answer is known by construction (flipped triangles, a cut seam,
// interpenetrating boxes, zero-area soups).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/degenerate_faces.hpp>
#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/mesh_check.hpp>
#include <nlgeo/geometry/mesh_io.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>

#include "tests/test_support.hpp"

namespace nlgeo {
namespace {

constexpr double pi = std::numbers::pi;

TriangleMesh load_bundled(const std::string& name) { return load_mesh(std::filesystem::path(NLGEO_SOURCE_DIR) / "data" / "meshes" / name); }

// ---- Test-side oracles, written independently of mesh_check.cpp / triangle_mesh.cpp ------------

const Vec3& corner(const TriangleMesh& m, std::size_t t, int k) {
  return m.vertices[static_cast<std::size_t>(m.triangles[t][static_cast<std::size_t>(k)])];
}

/// Sum of triangle areas in long double.
double direct_area(const TriangleMesh& m) {
  long double sum = 0.0L;
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const Vec3 n = cross(corner(m, t, 1) - corner(m, t, 0), corner(m, t, 2) - corner(m, t, 0));
    sum += 0.5L * static_cast<long double>(norm(n));
  }
  return static_cast<double>(sum);
}

/// Enclosed volume as the sum of tetrahedra from the vertex centroid (not the origin the library
/// uses): for a closed mesh the two must agree, which makes this an independent check.
double direct_volume(const TriangleMesh& m) {
  Vec3 c{0.0, 0.0, 0.0};
  for (const Vec3& v : m.vertices) c = c + v;
  c = (1.0 / static_cast<double>(m.vertices.size())) * c;
  long double six = 0.0L;
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const Vec3 a = corner(m, t, 0) - c, b = corner(m, t, 1) - c, d = corner(m, t, 2) - c;
    six += static_cast<long double>(dot(a, cross(b, d)));
  }
  return static_cast<double>(six / 6.0L);
}

/// Undirected edges (sorted vertex pairs) → list of (triangle, traversed low→high).
std::map<std::pair<int, int>, std::vector<std::pair<std::size_t, bool>>> edge_table(const TriangleMesh& m) {
  std::map<std::pair<int, int>, std::vector<std::pair<std::size_t, bool>>> edges;
  for (std::size_t t = 0; t < m.triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int a = m.triangles[t][static_cast<std::size_t>(k)], b = m.triangles[t][static_cast<std::size_t>((k + 1) % 3)];
      if (a != b) edges[{std::min(a, b), std::max(a, b)}].push_back({t, a < b});
    }
  return edges;
}

/// V − E + F over the referenced vertices.
std::int64_t euler_characteristic(const TriangleMesh& m) {
  std::set<int> used;
  for (const auto& tri : m.triangles) used.insert(tri.begin(), tri.end());
  return static_cast<std::int64_t>(used.size()) - static_cast<std::int64_t>(edge_table(m).size()) +
         static_cast<std::int64_t>(m.triangles.size());
}

using nlgeo_test::merge;

TriangleMesh flipped(TriangleMesh m) {
  for (auto& tri : m.triangles) std::swap(tri[1], tri[2]);
  return m;
}

bool any_warning_contains(const MeshReport& r, const std::string& word) {
  return r.orientation_warning.find(word) != std::string::npos ||
         std::any_of(r.warnings.begin(), r.warnings.end(), [&](const std::string& w) { return w.find(word) != std::string::npos; });
}

/// Every field of the report, for the determinism test.
void expect_identical(const MeshReport& a, const MeshReport& b) {
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.bounds.min, b.bounds.min);
  EXPECT_EQ(a.bounds.max, b.bounds.max);
  EXPECT_EQ(a.area, b.area);  // bitwise: same inputs, same order of summation
  EXPECT_EQ(a.signed_volume, b.signed_volume);
  EXPECT_EQ(a.boundary_edges, b.boundary_edges);
  EXPECT_EQ(a.non_manifold_edges, b.non_manifold_edges);
  EXPECT_EQ(a.orientation_conflicts, b.orientation_conflicts);
  EXPECT_EQ(a.components, b.components);
  EXPECT_EQ(a.non_orientable_components, b.non_orientable_components);
  EXPECT_EQ(a.degenerate_faces, b.degenerate_faces);
  EXPECT_EQ(a.self_intersections, b.self_intersections);
  EXPECT_EQ(a.self_intersections_capped, b.self_intersections_capped);
  EXPECT_EQ(a.closed, b.closed);
  EXPECT_EQ(a.consistently_oriented, b.consistently_oriented);
  EXPECT_EQ(a.outward, b.outward);
  ASSERT_EQ(a.regions.size(), b.regions.size());
  for (std::size_t i = 0; i < a.regions.size(); ++i) {
    EXPECT_EQ(a.regions[i].name, b.regions[i].name);
    EXPECT_EQ(a.regions[i].triangles, b.regions[i].triangles);
  }
  EXPECT_EQ(a.usable_for_signed_distance, b.usable_for_signed_distance);
  EXPECT_EQ(a.unusable_reason, b.unusable_reason);
  EXPECT_EQ(a.warnings, b.warnings);
}

// ---- Closed, good meshes -----------------------------------------------------------------------

/// The published properties of a closed good mesh: watertight, consistently and outwardly oriented,
/// one component, no self-intersections, usable, and area/volume equal to a direct computation.
void expect_closed_good(const TriangleMesh& mesh, std::int64_t genus) {
  const MeshReport r = check_mesh(mesh);
  EXPECT_EQ(r.triangles, static_cast<std::int64_t>(mesh.triangles.size()));
  EXPECT_EQ(r.boundary_edges, 0);
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_EQ(r.orientation_conflicts, 0);
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(r.non_orientable_components, 0);
  EXPECT_EQ(r.degenerate_faces, 0);
  EXPECT_TRUE(r.closed);
  EXPECT_TRUE(r.consistently_oriented);
  EXPECT_TRUE(r.outward);
  EXPECT_GT(r.signed_volume, 0.0);
  EXPECT_EQ(r.self_intersections, 0);
  EXPECT_FALSE(r.self_intersections_capped);
  EXPECT_TRUE(r.usable_for_signed_distance);
  EXPECT_TRUE(r.unusable_reason.empty()) << r.unusable_reason;
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
  EXPECT_NEAR(r.area, direct_area(mesh), 1e-12 * r.area);
  EXPECT_NEAR(r.signed_volume, direct_volume(mesh), 1e-10 * std::abs(r.signed_volume));
  // Euler characteristic of a closed orientable surface: χ = 2 − 2g per component.
  EXPECT_EQ(euler_characteristic(mesh), 2 * r.components - 2 * genus);
  std::int64_t region_triangles = 0;
  for (const RegionCount& region : r.regions) region_triangles += region.triangles;
  EXPECT_EQ(region_triangles, r.triangles);
}

TEST(MeshCheck, SpotIsClosedOutwardAndSelfIntersectionFree) {
  const TriangleMesh mesh = load_bundled("spot.obj");
  EXPECT_EQ(mesh.triangles.size(), 5856u);
  expect_closed_good(mesh, 0);
  EXPECT_NEAR(check_mesh(mesh).signed_volume, 0.718, 0.0005);  // published +0.718
}

TEST(MeshCheck, TorusIsClosedOutwardGenusOneWithPublishedVolume) {
  const TriangleMesh mesh = load_bundled("torus.obj");
  EXPECT_EQ(mesh.triangles.size(), 4608u);
  expect_closed_good(mesh, 1);
  const MeshReport r = check_mesh(mesh);
  EXPECT_NEAR(r.signed_volume, 1.2188, 5e-5);  // published mesh volume
  // The vertices lie on the torus R = 1, r = 0.25, so the inscribed mesh has slightly less volume
  // than the analytic 2π²Rr² = 1.2337 and less area than 4π²Rr.
  EXPECT_LT(r.signed_volume, 2.0 * pi * pi * 0.25 * 0.25);
  EXPECT_LT(r.area, 4.0 * pi * pi * 0.25);
  EXPECT_GT(r.area, 0.98 * 4.0 * pi * pi * 0.25);
}

TEST(MeshCheck, BobSmallIsClosedOutwardGenusOne) {
  const TriangleMesh mesh = load_bundled("bob_small.ply");
  EXPECT_EQ(mesh.triangles.size(), 500u);
  expect_closed_good(mesh, 1);
}

TEST(MeshCheck, PlateHolesIsClosedOutwardGenusFive) {
  const TriangleMesh mesh = load_bundled("plate_holes.STL");
  EXPECT_EQ(mesh.triangles.size(), 1252u);
  expect_closed_good(mesh, 5);
  // A plate of 203.2 × 304.8 × 12.7 mm with five through-holes: less than the full slab.
  const double slab = 203.2 * 304.8 * 12.7;
  const double volume = check_mesh(mesh).signed_volume;
  EXPECT_LT(volume, slab);
  EXPECT_GT(volume, 0.5 * slab);
}

TEST(MeshCheck, TessellatedTorusIsClosedOutwardGenusOne) {
  expect_closed_good(tessellate_torus({0.1, 0.2, -0.3}, {1.0, 1.0, 0.0}, 1.0, 0.3, 48, 24), 1);
}

TEST(MeshCheck, BallAreaAndVolumeAreWithinTessellationErrorAndConvergeAtSecondOrder) {
  // The icosphere's vertices lie on the sphere, so it is convex and lies inside the ball of radius
  // R, and it contains the ball of radius ρ = the smallest distance from the centre to a face
  // plane. Area and volume are monotone under inclusion of convex bodies, so both lie between
  // those of the two balls; ρ is measured here, face by face.
  const Vec3 centre{0.3, -0.2, 0.1};
  const double R = 0.7;
  std::vector<double> area_error, volume_error;
  for (int s = 2; s <= 5; ++s) {
    const TriangleMesh mesh = tessellate_ball(centre, R, s);
    expect_closed_good(mesh, 0);
    const MeshReport r = check_mesh(mesh);
    double rho = R;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      const Vec3 n = normalized(cross(corner(mesh, t, 1) - corner(mesh, t, 0), corner(mesh, t, 2) - corner(mesh, t, 0)));
      rho = std::min(rho, std::abs(dot(n, corner(mesh, t, 0) - centre)));
    }
    EXPECT_GT(rho, R * (1.0 - 0.5 / std::pow(4.0, s)));  // face planes approach the sphere as h²
    EXPECT_LE(r.area, 4.0 * pi * R * R);
    EXPECT_GE(r.area, 4.0 * pi * rho * rho);
    EXPECT_LE(r.signed_volume, 4.0 / 3.0 * pi * R * R * R);
    EXPECT_GE(r.signed_volume, 4.0 / 3.0 * pi * rho * rho * rho);
    area_error.push_back(4.0 * pi * R * R - r.area);
    volume_error.push_back(4.0 / 3.0 * pi * R * R * R - r.signed_volume);
  }
  for (std::size_t i = 1; i < area_error.size(); ++i) {
    const double area_order = std::log2(area_error[i - 1] / area_error[i]);
    const double volume_order = std::log2(volume_error[i - 1] / volume_error[i]);
    EXPECT_NEAR(area_order, 2.0, 0.15) << "refinement " << i;
    EXPECT_NEAR(volume_order, 2.0, 0.15) << "refinement " << i;
  }
}

// ---- Open and defective bundled meshes ---------------------------------------------------------

TEST(MeshCheck, SphereWithHoleHasNineBoundaryEdgesAndIsUsable) {
  const TriangleMesh mesh = load_bundled("sphereWithHole.stl");
  const MeshReport r = check_mesh(mesh);
  EXPECT_EQ(r.triangles, 285);
  EXPECT_EQ(r.boundary_edges, 9);
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_EQ(r.orientation_conflicts, 0);
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(r.non_orientable_components, 0);
  EXPECT_FALSE(r.closed);
  EXPECT_TRUE(r.consistently_oriented);
  EXPECT_FALSE(r.outward);  // outward requires closed
  EXPECT_TRUE(r.usable_for_signed_distance);
  EXPECT_TRUE(r.unusable_reason.empty()) << r.unusable_reason;
  EXPECT_TRUE(any_warning_contains(r, "9 boundary edges"));
  EXPECT_NEAR(r.area, direct_area(mesh), 1e-12 * r.area);
}

TEST(MeshCheck, DemosthenesHasSixtySevenBoundaryEdgesAndIsUsable) {
  const TriangleMesh mesh = load_bundled("demosthenes-low-res.obj");
  const MeshReport r = check_mesh(mesh);
  EXPECT_EQ(r.triangles, 16719);
  EXPECT_EQ(r.boundary_edges, 67);
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_EQ(r.orientation_conflicts, 0);
  EXPECT_EQ(r.components, 1);
  EXPECT_FALSE(r.closed);
  EXPECT_TRUE(r.consistently_oriented);
  EXPECT_FALSE(r.outward);
  EXPECT_TRUE(r.usable_for_signed_distance);
  EXPECT_TRUE(any_warning_contains(r, "67 boundary edges"));
}

TEST(MeshCheck, SpiderHasPublishedDefectsAndIsUsable) {
  const TriangleMesh mesh = load_bundled("Spider_binary.stl");
  const MeshReport r = check_mesh(mesh);
  EXPECT_EQ(r.triangles, 1368);
  EXPECT_EQ(r.boundary_edges, 72);
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_EQ(r.orientation_conflicts, 10);
  EXPECT_EQ(r.components, 18);
  EXPECT_EQ(r.degenerate_faces, 56);
  EXPECT_FALSE(r.closed);
  EXPECT_FALSE(r.consistently_oriented);
  EXPECT_FALSE(r.outward);
  EXPECT_TRUE(r.usable_for_signed_distance);
  EXPECT_TRUE(r.unusable_reason.empty()) << r.unusable_reason;
  EXPECT_TRUE(any_warning_contains(r, "72 boundary edges"));
  EXPECT_TRUE(any_warning_contains(r, "10 edges with inconsistent winding"));
  EXPECT_TRUE(any_warning_contains(r, "sdf and solve reverse 4 triangles automatically"));
  EXPECT_EQ(r.orientation.rewound_triangles, 4);
  EXPECT_TRUE(any_warning_contains(r, "56 zero-area triangles"));
  EXPECT_FALSE(any_warning_contains(r, "non-manifold"));
  const OrientationResult o = consistent_orientation(mesh);
  EXPECT_EQ(o.components, 18);
  EXPECT_EQ(o.non_orientable_components, 0);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    ASSERT_GE(o.component[t], 0);
    ASSERT_LT(o.component[t], 18);
  }
}

// Regression: a collapsed triangle (a, a, b) used edge ab once in each direction, so a manifold
// edge it lay on counted as non-manifold and a collapsed triangle off the surface counted as a
// component of its own (Spider_binary.stl reported 16 non-manifold edges and 46 components).
TEST(MeshCheck, CollapsedTrianglesDoNotAddNonManifoldEdgesOrComponents) {
  TriangleMesh mesh = tessellate_ball({0.0, 0.0, 0.0}, 1.0, 2);
  const std::array<int, 3> first = mesh.triangles[0];
  mesh.triangles.push_back({first[0], first[0], first[1]});  // lies on the surface edge 01
  const int far_away = static_cast<int>(mesh.vertices.size());
  mesh.vertices.push_back({0.5, 0.0, 0.0});  // inside the ball, off the surface
  mesh.triangles.push_back({first[2], far_away, far_away});
  mesh.triangle_region.assign(mesh.triangles.size(), 0);
  const MeshReport r = check_mesh(mesh);
  EXPECT_EQ(r.degenerate_faces, 2);
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_EQ(r.boundary_edges, 0);
  EXPECT_EQ(r.orientation_conflicts, 0);
  EXPECT_EQ(r.components, 1);
  EXPECT_TRUE(r.closed);
  EXPECT_TRUE(r.outward);
  MeshRepairLog log;
  const MeshReport repaired = check_mesh(repair_mesh(mesh, {}, &log));
  EXPECT_EQ(log.removed_degenerate, 2);
  EXPECT_EQ(repaired.degenerate_faces, 0);
  EXPECT_TRUE(repaired.outward);
}

TEST(MeshCheck, MoebiusIsNonOrientableAndNotUsable) {
  const TriangleMesh mesh = load_bundled("moebius.obj");
  const MeshReport r = check_mesh(mesh);
  EXPECT_EQ(r.triangles, 448);
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(r.non_orientable_components, 1);
  EXPECT_EQ(r.boundary_edges, 112);
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_EQ(r.orientation_conflicts, 4);
  EXPECT_EQ(euler_characteristic(mesh), 0);  // published χ = 0
  EXPECT_FALSE(r.closed);
  EXPECT_FALSE(r.consistently_oriented);
  EXPECT_FALSE(r.outward);
  EXPECT_FALSE(r.usable_for_signed_distance);
  EXPECT_NE(r.unusable_reason.find("non-orientable"), std::string::npos) << r.unusable_reason;
  const OrientationResult o = consistent_orientation(mesh);
  EXPECT_EQ(o.components, 1);
  EXPECT_EQ(o.non_orientable_components, 1);
}

// ---- Constructed defects -----------------------------------------------------------------------

TEST(MeshCheck, InterpenetratingBoxesSelfIntersectAndDisjointBoxesDoNot) {
  const TriangleMesh box = tessellate_box({0.0, 0.0, 0.0}, {1.0, 1.0, 1.0});
  const TriangleMesh overlapping = merge({box, tessellate_box({0.5, 0.3, 0.4}, {1.5, 1.3, 1.4})});
  const TriangleMesh disjoint = merge({box, tessellate_box({2.0, 0.3, 0.4}, {3.0, 1.3, 1.4})});

  const MeshReport o = check_mesh(overlapping);
  EXPECT_GT(o.self_intersections, 0);
  EXPECT_FALSE(o.self_intersections_capped);
  EXPECT_TRUE(any_warning_contains(o, "self-intersecting"));
  // Each box on its own is a clean closed outward surface; only the intersection test sees it.
  EXPECT_TRUE(o.closed);
  EXPECT_TRUE(o.outward);
  EXPECT_EQ(o.components, 2);

  const MeshReport d = check_mesh(disjoint);
  EXPECT_EQ(d.self_intersections, 0);
  EXPECT_FALSE(d.self_intersections_capped);
  EXPECT_TRUE(d.warnings.empty()) << d.warnings.front();
  EXPECT_TRUE(d.closed);
  EXPECT_TRUE(d.outward);
  EXPECT_EQ(d.components, 2);
  EXPECT_NEAR(d.signed_volume, 2.0, 1e-12);
  EXPECT_NEAR(d.area, 12.0, 1e-12);
  EXPECT_TRUE(d.usable_for_signed_distance);

  // Switching the test off reports nothing, even on the overlapping pair.
  const MeshReport off = check_mesh(overlapping, {.self_intersections = false});
  EXPECT_EQ(off.self_intersections, 0);
  EXPECT_FALSE(off.self_intersections_capped);
}

TEST(MeshCheck, SelfIntersectionCapStopsCountingAndSaysSo) {
  const TriangleMesh overlapping =
      merge({tessellate_box({0.0, 0.0, 0.0}, {1.0, 1.0, 1.0}), tessellate_box({0.5, 0.3, 0.4}, {1.5, 1.3, 1.4})});
  const MeshReport uncapped = check_mesh(overlapping);
  ASSERT_GT(uncapped.self_intersections, 1);  // otherwise the cap below would not bite
  const MeshReport capped = check_mesh(overlapping, {.self_intersection_cap = 1});
  EXPECT_EQ(capped.self_intersections, 1);
  EXPECT_TRUE(capped.self_intersections_capped);
  // A cap above the true count is not hit.
  const MeshReport roomy = check_mesh(overlapping, {.self_intersection_cap = uncapped.self_intersections + 1});
  EXPECT_EQ(roomy.self_intersections, uncapped.self_intersections);
  EXPECT_FALSE(roomy.self_intersections_capped);
}

TEST(MeshCheck, ZeroAreaMeshIsNotUsable) {
  TriangleMesh mesh;
  mesh.region_names = {"surface"};
  mesh.vertices = {{0.0, 0.0, 0.0}, {1.0, 1.0, 1.0}, {2.0, 2.0, 2.0}, {3.0, 3.0, 3.0}};
  mesh.triangles = {{0, 1, 2}, {1, 2, 3}, {0, 3, 2}, {0, 0, 1}};  // collinear or repeated corners
  mesh.triangle_region.assign(mesh.triangles.size(), 0);
  const MeshReport r = check_mesh(mesh);
  EXPECT_EQ(r.degenerate_faces, 4);
  EXPECT_EQ(r.area, 0.0);
  EXPECT_EQ(r.self_intersections, 0);
  EXPECT_FALSE(r.usable_for_signed_distance);
  EXPECT_NE(r.unusable_reason.find("zero area"), std::string::npos) << r.unusable_reason;
}

TEST(MeshCheck, EmptyMeshIsReportedNotThrown) {
  TriangleMesh mesh;
  mesh.region_names = {"surface"};
  MeshReport r;
  EXPECT_NO_THROW(r = check_mesh(mesh));
  EXPECT_EQ(r.triangles, 0);
  EXPECT_EQ(r.components, 0);
  EXPECT_FALSE(r.usable_for_signed_distance);
  EXPECT_FALSE(r.unusable_reason.empty());
}

TEST(MeshCheck, InwardBallIsNotOutwardAndWarns) {
  const TriangleMesh ball = tessellate_ball({0.0, 0.0, 0.0}, 1.0, 3);
  const MeshReport r = check_mesh(flipped(ball));
  EXPECT_TRUE(r.closed);
  EXPECT_TRUE(r.consistently_oriented);
  EXPECT_FALSE(r.outward);
  EXPECT_LT(r.signed_volume, 0.0);
  EXPECT_NEAR(r.signed_volume, -check_mesh(ball).signed_volume, 1e-12);
  EXPECT_TRUE(any_warning_contains(r, "1 closed shell facing the wrong way"));
  EXPECT_TRUE(r.usable_for_signed_distance);
}

// ---- Faces with no area, absorbed ----------------------------------------------------------------

/// The ball with three kinds of faces that carry no area: a collapsed face (a repeated vertex), a
/// needle (a vertex duplicated at one position, its copy used by a face of zero area), and a cap
/// (a vertex on the middle of an edge, as a T-junction exporter leaves it: one side's face split
/// there, the other side's face kept, and the zero-area face between them). Closed by
/// construction: every directed edge has its reverse.
TriangleMesh ball_with_zero_area_faces(const TriangleMesh& ball) {
  TriangleMesh m = ball;
  const std::array<int, 3> t0 = m.triangles[0];
  m.triangles.push_back({t0[0], t0[0], t0[1]});  // collapsed
  // A cap on edge (a, b) shared by faces T1 = (a, b, c) and T2 = (b, a, d).
  const int a = t0[0], b = t0[1];
  std::size_t t2 = 0;
  for (std::size_t t = 1; t < ball.triangles.size(); ++t)
    for (int k = 0; k < 3; ++k)
      if (m.triangles[t][static_cast<std::size_t>(k)] == b && m.triangles[t][static_cast<std::size_t>((k + 1) % 3)] == a) t2 = t;
  EXPECT_NE(t2, 0U);
  std::array<int, 3> f2 = m.triangles[t2];
  while (!(f2[0] == b && f2[1] == a)) std::rotate(f2.begin(), f2.begin() + 1, f2.end());
  const int mid = static_cast<int>(m.vertices.size());
  m.vertices.push_back(0.5 * (m.vertices[static_cast<std::size_t>(a)] + m.vertices[static_cast<std::size_t>(b)]));
  m.triangles[t2] = {b, mid, f2[2]};
  m.triangles.push_back({mid, a, f2[2]});
  m.triangles.push_back({b, a, mid});  // the cap: zero area, its corner on the edge it spans
  // A needle: a copy of a vertex at the same position, joined to it by a face of zero area.
  const std::array<int, 3> t5 = m.triangles[5];
  const int copy = static_cast<int>(m.vertices.size());
  m.vertices.push_back(m.vertices[static_cast<std::size_t>(t5[0])]);
  m.triangles.push_back({t5[0], copy, t5[1]});
  m.triangle_region.assign(m.triangles.size(), 0);
  return m;
}

TEST(DegenerateFaces, AreAbsorbedSoThatAClosedMeshStaysClosedWithItsAreaAndVolume) {
  const TriangleMesh ball = tessellate_ball({0.1, -0.2, 0.3}, 0.7, 2);
  const TriangleMesh dirty = ball_with_zero_area_faces(ball);
  const MeshReport before = check_mesh(dirty);
  EXPECT_EQ(before.degenerate_faces, 3);
  EXPECT_FALSE(before.closed) << "the cap's edges have a face on one side only once it is skipped";
  DegenerateFaceLog log;
  const TriangleMesh absorbed = absorb_degenerate_faces(dirty, degenerate_face_tolerance(dirty), &log);
  EXPECT_EQ(log.degenerate_faces, 3);
  EXPECT_EQ(log.needles, 2);
  EXPECT_EQ(log.caps, 1);
  EXPECT_EQ(log.split_faces, 1);
  EXPECT_EQ(log.removed_faces, 3);
  EXPECT_EQ(log.where.size(), 3U);
  const MeshReport after = check_mesh(absorbed);
  EXPECT_EQ(after.degenerate_faces, 0);
  EXPECT_TRUE(after.closed);
  EXPECT_TRUE(after.consistently_oriented);
  EXPECT_TRUE(after.outward);
  EXPECT_TRUE(is_closed_and_oriented(absorbed));
  EXPECT_EQ(after.triangles, static_cast<std::int64_t>(ball.triangles.size()) + 2)
      << "T2 split by the construction, T1 at the cap's corner";
  EXPECT_EQ(after.vertices, static_cast<std::int64_t>(ball.vertices.size()) + 1) << "the edge's midpoint stays; the copy goes";
  EXPECT_NEAR(after.area, check_mesh(ball).area, 1e-13 * after.area);
  EXPECT_NEAR(after.signed_volume, check_mesh(ball).signed_volume, 1e-13 * after.signed_volume);
  // Nothing to do on a clean mesh, and absorbing twice changes nothing more.
  DegenerateFaceLog none;
  EXPECT_EQ(absorb_degenerate_faces(ball, degenerate_face_tolerance(ball), &none).triangles, ball.triangles);
  EXPECT_FALSE(none.changed());
  EXPECT_EQ(absorb_degenerate_faces(absorbed, degenerate_face_tolerance(absorbed)).triangles, absorbed.triangles);
}

TEST(DegenerateFaces, SliversBelowTheToleranceAreCapsAndThoseAboveItStay) {
  // A square of two triangles with a vertex just off its diagonal: the two faces on either side
  // of it are slivers of height 1e-9 (a cap each) or 1e-3 (real faces).
  for (const double height : {1e-9, 1e-3}) {
    TriangleMesh m;
    m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5 + height, 0.5 - height, 0}};
    m.triangles = {{0, 1, 4}, {1, 2, 4}, {0, 4, 2}, {0, 2, 3}};  // (0, 4, 2) spans the diagonal
    m.region_names = {"surface"};
    m.triangle_region.assign(m.triangles.size(), 0);
    DegenerateFaceLog log;
    const TriangleMesh out = absorb_degenerate_faces(m, 1e-7 * bounding_box(m).diagonal(), &log);
    EXPECT_EQ(log.degenerate_faces, height < 1e-7 ? 1 : 0) << height;
    double area = 0.0;
    for (std::size_t t = 0; t < out.triangles.size(); ++t) area += triangle_area(out, static_cast<int>(t));
    EXPECT_NEAR(area, 1.0, 1e-8) << height;
  }
}

// ---- Repairs -----------------------------------------------------------------------------------

TEST(MeshRepair, SpiderLosesItsDegenerateFacesAndWindingConflicts) {
  const TriangleMesh mesh = load_bundled("Spider_binary.stl");
  MeshRepairLog log;
  const TriangleMesh repaired = repair_mesh(mesh, {}, &log);
  EXPECT_EQ(log.removed_degenerate, 56);
  EXPECT_EQ(repaired.triangles.size(), mesh.triangles.size() - 56);
  EXPECT_EQ(repaired.triangle_region.size(), repaired.triangles.size());
  const MeshReport r = check_mesh(repaired);
  EXPECT_EQ(r.degenerate_faces, 0);
  EXPECT_EQ(r.orientation_conflicts, 0);
  EXPECT_EQ(r.non_orientable_components, 0);
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_TRUE(r.consistently_oriented);
  EXPECT_TRUE(r.usable_for_signed_distance);
  // Removing zero-area faces leaves the area unchanged.
  EXPECT_NEAR(r.area, check_mesh(mesh).area, 1e-12 * r.area);
  // Repair is a pure function of its input.
  MeshRepairLog again;
  const TriangleMesh twice = repair_mesh(mesh, {}, &again);
  EXPECT_EQ(twice.vertices, repaired.vertices);
  EXPECT_EQ(twice.triangles, repaired.triangles);
  EXPECT_EQ(again.flipped_triangles, log.flipped_triangles);
}

TEST(MeshRepair, FlippedBallBecomesOutward) {
  const TriangleMesh ball = tessellate_ball({0.1, 0.0, -0.2}, 1.0, 3);
  MeshRepairLog log;
  const TriangleMesh repaired = repair_mesh(flipped(ball), {}, &log);
  EXPECT_EQ(log.flipped_triangles, static_cast<std::int64_t>(ball.triangles.size()));
  EXPECT_EQ(log.removed_degenerate, 0);
  EXPECT_EQ(log.merged_vertices, 0);
  const MeshReport r = check_mesh(repaired);
  EXPECT_TRUE(r.outward);
  EXPECT_TRUE(r.warnings.empty()) << r.warnings.front();
  EXPECT_NEAR(r.signed_volume, check_mesh(ball).signed_volume, 1e-12);
  // An already outward ball is left alone.
  MeshRepairLog untouched;
  const TriangleMesh same = repair_mesh(ball, {}, &untouched);
  EXPECT_EQ(untouched.flipped_triangles, 0);
  EXPECT_EQ(same.triangles, ball.triangles);
}

TEST(MeshRepair, StitchingClosesABallCutAlongASeam) {
  // Cut the ball along z ≈ 0: triangles of the lower half use displaced copies of the seam
  // vertices, as if the halves had been exported separately.
  const TriangleMesh ball = tessellate_ball({0.0, 0.0, 0.0}, 1.0, 3);
  const double shift = 1e-9 * bounding_box(ball).diagonal();
  auto lower = [&](const std::array<int, 3>& tri) {
    double z = 0.0;
    for (int v : tri) z += ball.vertices[static_cast<std::size_t>(v)][2];
    return z < 0.0;
  };
  std::vector<int> in_upper(ball.vertices.size(), 0), in_lower(ball.vertices.size(), 0);
  for (const auto& tri : ball.triangles)
    for (int v : tri) (lower(tri) ? in_lower : in_upper)[static_cast<std::size_t>(v)] = 1;
  TriangleMesh cut = ball;
  std::vector<int> copy_of(ball.vertices.size(), -1);
  for (std::size_t v = 0; v < ball.vertices.size(); ++v)
    if (in_upper[v] && in_lower[v]) {
      copy_of[v] = static_cast<int>(cut.vertices.size());
      cut.vertices.push_back(ball.vertices[v] + Vec3{shift, -shift, shift});
    }
  const std::int64_t seam_vertices = static_cast<std::int64_t>(cut.vertices.size() - ball.vertices.size());
  ASSERT_GT(seam_vertices, 2);
  std::int64_t seam_edges = 0;  // edges between an upper and a lower triangle
  for (const auto& [edge, list] : edge_table(ball))
    seam_edges += lower(ball.triangles[list[0].first]) != lower(ball.triangles[list[1].first]) ? 1 : 0;
  for (auto& tri : cut.triangles)
    if (lower(tri))
      for (int& v : tri)
        if (copy_of[static_cast<std::size_t>(v)] >= 0) v = copy_of[static_cast<std::size_t>(v)];

  const MeshReport before = check_mesh(cut);
  EXPECT_FALSE(before.closed);
  EXPECT_EQ(before.boundary_edges, 2 * seam_edges);  // each seam edge is now open on both sides
  EXPECT_EQ(before.components, 2);

  MeshRepairLog log;
  const TriangleMesh stitched = repair_mesh(cut, {}, &log);
  EXPECT_EQ(log.merged_vertices, seam_vertices);
  EXPECT_EQ(log.removed_degenerate, 0);
  EXPECT_EQ(log.flipped_triangles, 0);
  EXPECT_EQ(stitched.vertices.size(), ball.vertices.size());
  EXPECT_EQ(stitched.triangles.size(), ball.triangles.size());
  const MeshReport after = check_mesh(stitched);
  EXPECT_TRUE(after.closed);
  EXPECT_TRUE(after.outward);
  EXPECT_EQ(after.components, 1);
  EXPECT_EQ(euler_characteristic(stitched), 2);

  // With stitching off the cut stays open.
  const TriangleMesh unstitched = repair_mesh(cut, {.stitch = false}, nullptr);
  EXPECT_EQ(check_mesh(unstitched).boundary_edges, 2 * seam_edges);
}

// ---- Orientation -------------------------------------------------------------------------------

TEST(MeshOrientation, FindsExactlyTheRandomlyFlippedTrianglesPerComponent) {
  const TriangleMesh clean =
      merge({tessellate_ball({0.0, 0.0, 0.0}, 1.0, 3), tessellate_torus({4.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 1.0, 0.3, 32, 16)});
  std::mt19937 rng(20240611);
  std::bernoulli_distribution coin(0.05);
  std::vector<bool> was_flipped(clean.triangles.size(), false);
  TriangleMesh mesh = clean;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    if (coin(rng)) {
      was_flipped[t] = true;
      std::swap(mesh.triangles[t][1], mesh.triangles[t][2]);
    }
  const auto n_flipped = std::count(was_flipped.begin(), was_flipped.end(), true);
  ASSERT_GT(n_flipped, 10);

  const OrientationResult o = consistent_orientation(mesh);
  EXPECT_EQ(o.components, 2);
  EXPECT_EQ(o.non_orientable_components, 0);
  ASSERT_EQ(o.flip.size(), mesh.triangles.size());
  ASSERT_EQ(o.component.size(), mesh.triangles.size());
  // Up to one global flip per component, o.flip is exactly the set flipped above.
  const std::size_t ball_triangles = 20 * 64;
  for (int c = 0; c < 2; ++c) {
    const std::size_t begin = c == 0 ? 0 : ball_triangles, end = c == 0 ? ball_triangles : mesh.triangles.size();
    const int label = o.component[begin];
    const bool global = o.flip[begin] != was_flipped[begin];
    std::size_t mismatches = 0;
    for (std::size_t t = begin; t < end; ++t) {
      EXPECT_EQ(o.component[t], label) << "triangle " << t;
      mismatches += (o.flip[t] != (was_flipped[t] != global)) ? 1 : 0;
    }
    EXPECT_EQ(mismatches, 0u) << "component " << c;
  }
  EXPECT_NE(o.component[0], o.component[ball_triangles]);

  // check_mesh counts one winding conflict per edge between a flipped and an unflipped triangle.
  std::int64_t conflicts = 0;
  for (const auto& [edge, list] : edge_table(mesh)) {
    ASSERT_EQ(list.size(), 2u);
    conflicts += was_flipped[list[0].first] != was_flipped[list[1].first] ? 1 : 0;
  }
  const MeshReport r = check_mesh(mesh);
  EXPECT_EQ(r.orientation_conflicts, conflicts);
  EXPECT_FALSE(r.consistently_oriented);
  EXPECT_FALSE(r.outward);
  EXPECT_TRUE(r.closed);

  // Repair restores the original orientation exactly.
  MeshRepairLog log;
  const TriangleMesh repaired = repair_mesh(mesh, {.remove_degenerate = false, .stitch = false}, &log);
  EXPECT_EQ(log.flipped_triangles, n_flipped);
  const MeshReport after = check_mesh(repaired);
  EXPECT_TRUE(after.outward);
  EXPECT_EQ(after.orientation_conflicts, 0);
  EXPECT_NEAR(after.signed_volume, check_mesh(clean).signed_volume, 1e-12);
}

// ---- Determinism -------------------------------------------------------------------------------

TEST(MeshCheck, ReportIsDeterministic) {
  for (const char* name : {"Spider_binary.stl", "moebius.obj", "sphereWithHole.stl", "bob_small.ply"}) {
    SCOPED_TRACE(name);
    const TriangleMesh mesh = load_bundled(name);
    const MeshReport first = check_mesh(mesh);
    const MeshReport second = check_mesh(mesh);
    expect_identical(first, second);
    const OrientationResult a = consistent_orientation(mesh), b = consistent_orientation(mesh);
    EXPECT_EQ(a.flip, b.flip);
    EXPECT_EQ(a.component, b.component);
  }
}

}  // namespace
}  // namespace nlgeo

namespace nlgeo {
namespace {

// Regression: orient_polygon_soup splits the pinched boundary vertices of sphereWithHole and the
// seam of the Möbius band, after which CGAL reported touching neighbours as intersecting (5 and
// 447 false pairs). A brute force with exact predicates finds 0, 0 and Spider's 317 real pairs.
TEST(MeshCheck, SplitVerticesDoNotCountAsSelfIntersections) {
  const std::string dir = std::string(NLGEO_SOURCE_DIR) + "/data/meshes/";
  EXPECT_EQ(check_mesh(load_mesh(dir + "sphereWithHole.stl")).self_intersections, 0);
  EXPECT_EQ(check_mesh(load_mesh(dir + "moebius.obj")).self_intersections, 0);
  EXPECT_EQ(check_mesh(load_mesh(dir + "Spider_binary.stl")).self_intersections, 317);
}

}  // namespace
}  // namespace nlgeo
