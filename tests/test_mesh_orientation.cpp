// outward_orientation and the one rule for "encloses nothing": every closed component outward (or
// inward inside another: a cavity), faces wound against their neighbours rewound, open pieces
// facing inward reversed together, and the signed distance of the prepared mesh negative inside
// every closed body of the file. The oracle is the exact winding number of the oriented mesh
// (1 inside a body, 0 outside, 0 in a cavity) and the boxes' own inside test.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/mesh_check.hpp>
#include <nlgeo/geometry/mesh_orientation.hpp>
#include <nlgeo/geometry/mesh_preparation.hpp>
#include <nlgeo/geometry/winding_number.hpp>

#include "tests/test_support.hpp"

namespace nlgeo {
namespace {

using nlgeo_test::merge;

/// `m` with the triangles `which` reversed.
TriangleMesh reversed(TriangleMesh m, const std::vector<int>& which) {
  for (int t : which) std::swap(m.triangles[static_cast<std::size_t>(t)][1], m.triangles[static_cast<std::size_t>(t)][2]);
  return m;
}

std::vector<int> range(int begin, int end) {
  std::vector<int> r;
  for (int t = begin; t < end; ++t) r.push_back(t);
  return r;
}

/// Edge-disjoint triangles of a tessellated ball (every 7th from the start): reversing k of them
/// makes exactly 3k edges conflict with their neighbours.
std::vector<int> scattered(int count) {
  std::vector<int> r;
  for (int i = 0; i < count; ++i) r.push_back(7 * i);
  return r;
}

double exact_winding(const TriangleMesh& m, const Vec3& q) { return winding_number_brute_force(m, q); }

TEST(MeshOrientation, TwoClosedBodiesWithADozenEdgesWoundAgainstTheirNeighboursBecomeConsistentAndOutward) {
  // CAD exports: two solids in one file, each with 4 faces (12 edges) wound the wrong way, the
  // second written inward as a whole.
  const TriangleMesh a = tessellate_ball({0.0, 0.0, 0.0}, 1.0, 2), b = tessellate_ball({3.0, 0.0, 0.0}, 1.0, 2);
  const int na = static_cast<int>(a.triangles.size());
  TriangleMesh b_inward = reversed(b, range(0, static_cast<int>(b.triangles.size())));
  const TriangleMesh mesh = merge({reversed(a, scattered(4)), reversed(b_inward, scattered(4))});
  const MeshReport before = check_mesh(mesh);
  EXPECT_EQ(before.orientation_conflicts, 24);
  EXPECT_TRUE(before.usable_for_signed_distance) << before.unusable_reason;
  const OrientationFix& fix = before.orientation;
  EXPECT_EQ(fix.rewound_triangles, 8);
  EXPECT_EQ(fix.reversed_closed_components, 1);
  EXPECT_EQ(fix.flipped.size(), 4U + (static_cast<std::size_t>(na) - 4U));
  const TriangleMesh oriented = apply_orientation(mesh, fix);
  const MeshReport after = check_mesh(oriented);
  EXPECT_TRUE(after.consistently_oriented);
  EXPECT_TRUE(after.outward);
  EXPECT_FALSE(after.orientation.changes_anything());
  EXPECT_NEAR(exact_winding(oriented, {0.0, 0.0, 0.0}), 1.0, 1e-9);
  EXPECT_NEAR(exact_winding(oriented, {3.0, 0.0, 0.0}), 1.0, 1e-9);
  EXPECT_NEAR(exact_winding(oriented, {1.5, 2.0, 0.0}), 0.0, 1e-9);
}

TEST(MeshOrientation, BoxWithEightOfItsTwelveTrianglesInwardIsTurnedOutwardWhole) {
  // The second box is mostly inward: its majority decides its winding, then its volume its side.
  const TriangleMesh first = tessellate_box({0.0, 0.0, 0.0}, {1.0, 1.0, 1.0}), second = tessellate_box({2.0, 0.0, 0.0}, {3.0, 1.0, 1.0});
  const TriangleMesh mesh = merge({first, reversed(second, range(0, 8))});
  const OrientationFix fix = outward_orientation(mesh);
  const TriangleMesh oriented = apply_orientation(mesh, fix);
  EXPECT_EQ(fix.rewound_triangles, 4);  // the 4 the majority disagrees with
  EXPECT_EQ(fix.flipped.size(), 8U);    // after the whole box turns: the 8 inward ones
  EXPECT_TRUE(check_mesh(oriented).outward);
  EXPECT_NEAR(exact_winding(oriented, {2.5, 0.5, 0.5}), 1.0, 1e-9);
}

TEST(MeshOrientation, CavityOfAHollowBallFacesInwardWhateverTheFileSays) {
  const TriangleMesh outer = tessellate_ball({0.0, 0.0, 0.0}, 1.0, 2), inner = tessellate_ball({0.1, 0.0, 0.0}, 0.5, 2);
  const int n_inner = static_cast<int>(inner.triangles.size());
  for (const bool inner_outward : {true, false}) {
    SCOPED_TRACE(inner_outward ? "cavity written outward" : "both written inward");
    const TriangleMesh shell =
        inner_outward ? merge({outer, inner})
                      : merge({reversed(outer, range(0, static_cast<int>(outer.triangles.size()))), reversed(inner, range(0, n_inner))});
    const OrientationFix fix = outward_orientation(shell);
    EXPECT_EQ(fix.cavities, 1);
    EXPECT_EQ(fix.reversed_closed_components, 1);
    const TriangleMesh oriented = apply_orientation(shell, fix);
    EXPECT_NEAR(exact_winding(oriented, {0.0, 0.8, 0.0}), 1.0, 1e-9);  // in the wall
    EXPECT_NEAR(exact_winding(oriented, {0.1, 0.0, 0.0}), 0.0, 1e-9);  // in the cavity
    EXPECT_TRUE(check_mesh(oriented).usable_for_signed_distance);
  }
}

TEST(MeshOrientation, OverlappingPartsBothFaceOutwardAndNestedBodiesInACavityOutward) {
  // Overlap: some vertices of each inside the other, so neither is a cavity of the other.
  const TriangleMesh overlap = merge({tessellate_box({0.0, 0.0, 0.0}, {1.0, 1.0, 1.0}), tessellate_box({0.5, 0.3, 0.4}, {1.5, 1.3, 1.4})});
  EXPECT_FALSE(outward_orientation(overlap).changes_anything());
  // A solid ball inside the cavity of a hollow ball: depth 2, outward.
  const TriangleMesh nested =
      merge({tessellate_ball({0.0, 0.0, 0.0}, 1.0, 2), reversed(tessellate_ball({0.0, 0.0, 0.0}, 0.7, 2), range(0, 320)),
             tessellate_ball({0.0, 0.0, 0.0}, 0.3, 2)});
  const OrientationFix fix = outward_orientation(nested);
  EXPECT_FALSE(fix.changes_anything());
  EXPECT_EQ(fix.cavities, 1);
}

TEST(MeshOrientation, OpenPiecesFacingInwardAreReversedTogether) {
  // A ball with a hole, written inward (like assimp's Wuson.off): the winding number would put
  // its inside at w = -1.
  TriangleMesh ball = tessellate_ball({0.0, 0.0, 0.0}, 1.0, 2);
  ball.triangles.erase(ball.triangles.begin());
  ball.triangle_region.erase(ball.triangle_region.begin());
  const TriangleMesh inward = reversed(ball, range(0, static_cast<int>(ball.triangles.size())));
  const OrientationFix fix = outward_orientation(inward);
  EXPECT_EQ(fix.reversed_open_components, 1);
  EXPECT_EQ(fix.flipped.size(), ball.triangles.size());
  EXPECT_GT(winding_number_brute_force(apply_orientation(inward, fix), {0.0, 0.0, -0.2}), 0.5);
  EXPECT_FALSE(outward_orientation(ball).changes_anything());
}

TEST(MeshOrientation, ZeroAreaTrianglesAreNeverFlippedAndTheResultIsDeterministic) {
  TriangleMesh mesh = tessellate_ball({0.0, 0.0, 0.0}, 1.0, 2);
  mesh.triangles.push_back({0, 0, 1});
  mesh.triangle_region.push_back(0);
  const TriangleMesh inward = reversed(mesh, range(0, static_cast<int>(mesh.triangles.size()) - 1));
  const OrientationFix a = outward_orientation(inward), b = outward_orientation(inward);
  EXPECT_EQ(a.flipped, b.flipped);
  EXPECT_EQ(std::count(a.flipped.begin(), a.flipped.end(), static_cast<int>(mesh.triangles.size()) - 1), 0);
  EXPECT_EQ(a.flipped.size(), mesh.triangles.size() - 1);
}

// ---- One rule for "encloses nothing" --------------------------------------------------------

TriangleMesh from(const std::vector<Vec3>& vertices, const std::vector<std::array<int, 3>>& triangles) {
  TriangleMesh m;
  m.vertices = vertices;
  m.triangles = triangles;
  m.triangle_region.assign(triangles.size(), 0);
  m.region_names = {"surface"};
  return m;
}

TEST(EnclosesNothing, OneTriangleASheetAndFacesThatCancelAreRefusedByTheSameRule) {
  const std::vector<Vec3> square{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  const std::vector<std::pair<const char*, TriangleMesh>> nothing{
      {"one triangle", from(square, {{0, 1, 2}})},
      {"a flat square", from(square, {{0, 1, 2}, {0, 2, 3}})},
      {"two copies of a square, opposite winding, one diagonal", from(square, {{0, 1, 2}, {0, 2, 3}, {2, 1, 0}, {3, 2, 0}})},
      {"two copies of a square, opposite winding, other diagonals (closed, volume 0)",
       from(square, {{0, 1, 2}, {0, 2, 3}, {3, 1, 0}, {3, 2, 1}})},
      {"a tilted flat sheet", from({{0, 0, 0}, {1, 0, 1}, {1, 1, 1.5}, {0, 1, 0.5}}, {{0, 1, 2}, {0, 2, 3}})},
      // Between two triangles 0.2 apart the winding number reaches 0.73, but each closes onto itself.
      {"two triangles facing each other",
       from({{0, 0, 0}, {1, 0, 0}, {0.5, 0.866, 0}, {0, 0, 0.2}, {1, 0, 0.2}, {0.5, 0.866, 0.2}}, {{0, 1, 2}, {3, 5, 4}})},
      {"two triangles facing away",
       from({{0, 0, 0}, {1, 0, 0}, {0.5, 0.866, 0}, {0, 0, 0.2}, {1, 0, 0.2}, {0.5, 0.866, 0.2}}, {{0, 2, 1}, {3, 4, 5}})},
  };
  for (const auto& [what, mesh] : nothing) {
    SCOPED_TRACE(what);
    const MeshReport r = check_mesh(mesh);
    EXPECT_FALSE(r.usable_for_signed_distance);
    EXPECT_NE(r.unusable_reason.find("encloses no volume"), std::string::npos) << r.unusable_reason;
    EXPECT_THROW((void)prepare_mesh(mesh, "m"), InputError);
  }
  // A closed plate 1 x 1 x 0.001 encloses a volume the coarse lattice alone would miss.
  EXPECT_TRUE(check_mesh(tessellate_box({0.0, 0.0, 0.0}, {1.0, 1.0, 0.001})).usable_for_signed_distance);
  // So does an open bowl (its inside, where w > 1/2, is a lens near the bottom).
  TriangleMesh bowl = tessellate_ball({0.0, 0.0, 0.0}, 1.0, 3);
  TriangleMesh lower = bowl;
  lower.triangles.clear();
  lower.triangle_region.clear();
  for (std::size_t t = 0; t < bowl.triangles.size(); ++t) {
    const auto& tri = bowl.triangles[t];
    if (bowl.vertices[static_cast<std::size_t>(tri[0])][2] + bowl.vertices[static_cast<std::size_t>(tri[1])][2] +
            bowl.vertices[static_cast<std::size_t>(tri[2])][2] <
        0.0) {
      lower.triangles.push_back(tri);
      lower.triangle_region.push_back(0);
    }
  }
  EXPECT_TRUE(check_mesh(lower).usable_for_signed_distance);
}

// ---- The prepared mesh's signed distance agrees with its closed bodies ------------------------

TEST(PreparedMesh, SignedDistanceIsNegativeInsideEveryClosedBodyOfTheFile) {
  // Before, the second box's inside came out positive: dropped from the domain, with only
  // "8 edges with inconsistent winding" among the warnings.
  const Vec3 lo1{0.0, 0.0, 0.0}, hi1{1.0, 1.0, 1.0}, lo2{1.5, 0.0, 0.0}, hi2{2.5, 1.0, 1.0};
  const TriangleMesh mesh = merge({tessellate_box(lo1, hi1), reversed(tessellate_box(lo2, hi2), range(0, 8))});
  const PreparedMesh p = prepare_mesh(mesh, "two boxes");
  EXPECT_EQ(p.log.reversed_triangles, 8);
  ASSERT_EQ(p.changes.size(), 1U);
  EXPECT_NE(p.changes[0].find("reversed 8 triangles"), std::string::npos) << p.changes[0];
  const DistanceBand band = build_distance_band(p.mesh, {.voxel = 0.05, .half_width = 0.2});
  EXPECT_EQ(band.sign_method, "pseudo-normal");
  auto inside = [](const Vec3& x, const Vec3& lo, const Vec3& hi) {
    return x[0] > lo[0] && x[0] < hi[0] && x[1] > lo[1] && x[1] < hi[1] && x[2] > lo[2] && x[2] < hi[2];
  };
  std::size_t checked = 0, wrong = 0;
  for (std::size_t a = 0; a < band.active.size(); ++a) {
    const Vec3 x = band.active.position(a);
    if (std::abs(band.s[a]) < 1e-9) continue;
    const bool in = inside(x, lo1, hi1) || inside(x, lo2, hi2);
    wrong += (band.s[a] < 0.0) != in ? 1 : 0;
    ++checked;
  }
  EXPECT_GT(checked, 1000U);
  EXPECT_EQ(wrong, 0U);
}

}  // namespace
}  // namespace nlgeo
