// The solve job's geometry pieces: the band as a DistanceField (geometry/band_field), the
// thin-wall finder, and the smooth normals boundary data read (geometry/smooth_normals).
// Oracles: the band's own stored values, analytic shapes, the exact sphere normal.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/band_field.hpp>
#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/smooth_normals.hpp>

namespace nlgeo {
namespace {

TEST(BandField, AnswersLatticeNodesFromTheBandAndFarNodesWithTheSign) {
  const TriangleMesh ball = tessellate_ball({0.0, 0.0, 0.0}, 1.0, 3);
  const double h = 0.1;
  const DistanceBand band = build_distance_band(ball, {.voxel = h, .half_width = 0.3});
  const BandField field(band, nullptr);
  for (std::size_t a = 0; a < band.active.size(); a += 97) {
    const SurfacePoint q = field.query(band.active.position(a));
    EXPECT_EQ(q.s, band.s[a]);
    EXPECT_EQ(q.triangle, band.triangle[a]);
    EXPECT_EQ(q.normal, band.normal[a]);
  }
  // Off the band: the centre is far inside, a corner of a bigger box far outside.
  const SurfacePoint centre = field.query({0.0, 0.0, 0.0});
  EXPECT_LT(centre.s, -0.3);
  EXPECT_GT(field.query({1.6, 1.6, 1.6}).s, 0.3);
  EXPECT_EQ(centre.normal, (Vec3{0.0, 0.0, 0.0}));
  // Off the lattice there is no stored value: with no fallback that is an error.
  EXPECT_THROW(field.query({0.05, 0.0, 0.0}), ParameterError);
  const ExactDistance exact(ball);
  const BandField with_fallback(band, &exact);
  EXPECT_NEAR(with_fallback.query({0.95, 0.0, 0.0}).s, exact.query({0.95, 0.0, 0.0}).s, 0.0);
}

TEST(BandField, DerivesNormalsFromTheDistanceWhenTheBandHasNone) {
  const TriangleMesh ball = tessellate_ball({0.0, 0.0, 0.0}, 1.0, 4);
  const DistanceBand band = build_distance_band(ball, {.voxel = 0.05, .half_width = 0.15, .closest_points = false});
  ASSERT_TRUE(band.normal.empty());
  const BandField field(band, nullptr);
  double worst = 0.0;
  for (std::size_t a = 0; a < band.active.size(); ++a) {
    const Vec3 x = band.active.position(a);
    if (std::abs(band.s[a]) > 0.1) continue;  // central differences need both neighbours in the band
    const SurfacePoint q = field.query(x);
    worst = std::max(worst, 1.0 - dot(q.normal, (1.0 / norm(x)) * x));
  }
  EXPECT_LT(worst, 1e-2);  // 1 − cos of the angle to the radial direction
}

TEST(BandField, AlignedBoundsPutCellCentresOnTheLattice) {
  const TriangleMesh ball = tessellate_ball({0.013, 0.0, 0.0}, 1.0, 2);
  const DistanceBand band = build_distance_band(ball, {.voxel = 0.1, .half_width = 0.3});
  const BandField field(band, nullptr);
  const BoundingBox b = field.aligned_bounds(bounding_box(ball));
  for (int k = 0; k < 3; ++k) {
    const double first_centre = (b.min[static_cast<std::size_t>(k)] + 0.05) / 0.1;
    EXPECT_NEAR(first_centre, std::round(first_centre), 1e-9);
    EXPECT_LE(b.min[static_cast<std::size_t>(k)], bounding_box(ball).min[static_cast<std::size_t>(k)]);
  }
}

TEST(ThinFeature, FindsAPlateAndItsHalfThicknessButNotACube) {
  const double h = 0.02;
  const TriangleMesh plate = tessellate_box({0.0, 0.0, 0.0}, {1.0, 1.0, 0.1});
  const ThinFeature thin = thinnest_feature(build_distance_band(plate, {.voxel = h, .half_width = 0.1}), 0.08);
  EXPECT_GT(thin.nodes, 1000);  // the mid-plane sheet
  EXPECT_NEAR(thin.half_thickness, 0.05, h / 2);
  const TriangleMesh cube = tessellate_box({0.0, 0.0, 0.0}, {1.0, 1.0, 1.0});
  // The cube's depth ridges run to its edges and corners (|∇s| ≈ 0.71 there): not walls.
  EXPECT_EQ(thinnest_feature(build_distance_band(cube, {.voxel = h, .half_width = 0.1}), 0.08).nodes, 0);
}

TEST(ThinFeature, FindsTheGapBetweenTwoFacingBlocksButNoneOutsideOne) {
  const double h = 0.02;
  TriangleMesh slot = tessellate_box({0.0, 0.0, 0.0}, {1.0, 1.0, 0.4});
  const TriangleMesh upper = tessellate_box({0.0, 0.0, 0.46}, {1.0, 1.0, 0.86});
  const int offset = static_cast<int>(slot.vertices.size());
  slot.vertices.insert(slot.vertices.end(), upper.vertices.begin(), upper.vertices.end());
  for (auto t : upper.triangles) {
    for (auto& v : t) v += offset;
    slot.triangles.push_back(t);
  }
  slot.triangle_region.resize(slot.triangles.size(), 0);
  const DistanceBand band = build_distance_band(slot, {.voxel = h, .half_width = 0.1});
  const ThinFeature gap = thinnest_feature(band, 0.08, FeatureSide::outside);
  EXPECT_GT(gap.nodes, 1000);                           // the slot's mid-plane sheet
  EXPECT_NEAR(gap.half_thickness, 0.03, h / 2 + 1e-9);  // nodes straddling the mid-plane see h/2 less
  EXPECT_NEAR(gap.where[2], 0.43, h);
  EXPECT_EQ(thinnest_feature(band, 0.08).nodes, 0);  // the blocks themselves are 0.4 thick
  const TriangleMesh cube = tessellate_box({0.0, 0.0, 0.0}, {1.0, 1.0, 1.0});
  EXPECT_EQ(thinnest_feature(build_distance_band(cube, {.voxel = h, .half_width = 0.1}), 0.08, FeatureSide::outside).nodes, 0);
}

TEST(SmoothNormals, InterpolatedNormalsOfASphereAreFarCloserToRadialThanFaceNormals) {
  // Angle-weighted vertex normals of the (irregular) icosphere are not exactly radial, so the
  // interpolated normal does not converge at a clean order here; it is 7-20x closer than the face's.
  for (int level : {2, 3, 4}) {
    const TriangleMesh ball = tessellate_ball({0.0, 0.0, 0.0}, 1.0, level);
    const auto corners = corner_normals(ball);
    double worst_smooth = 0.0, worst_face = 0.0;
    for (std::size_t t = 0; t < ball.triangles.size(); t += 7) {
      const auto& tri = ball.triangles[t];
      // A point inside the triangle, off its centroid.
      const Vec3 p = 0.5 * ball.vertices[static_cast<std::size_t>(tri[0])] + 0.3 * ball.vertices[static_cast<std::size_t>(tri[1])] +
                     0.2 * ball.vertices[static_cast<std::size_t>(tri[2])];
      const Vec3 radial = (1.0 / norm(p)) * p;
      worst_smooth = std::max(worst_smooth, norm(interpolated_normal(ball, corners, static_cast<int>(t), p) - radial));
      const Vec3 f = triangle_area_normal(ball, static_cast<int>(t));
      worst_face = std::max(worst_face, norm((1.0 / norm(f)) * f - radial));
    }
    std::cout << "[ info     ] level " << level << ": worst |n - radial| smooth " << worst_smooth << ", face " << worst_face << "\n";
    EXPECT_LT(worst_smooth, 0.2 * worst_face) << "level " << level;  // measured 0.05, 0.14, 0.14
  }
}

TEST(SmoothNormals, CreasesKeepTheFaceNormal) {
  const TriangleMesh box = tessellate_box({0.0, 0.0, 0.0}, {1.0, 2.0, 3.0});
  const auto corners = corner_normals(box, 30.0);
  for (std::size_t t = 0; t < box.triangles.size(); ++t) {
    const Vec3 f = triangle_area_normal(box, static_cast<int>(t));
    for (const Vec3& n : corners[t]) EXPECT_NEAR(norm(n - (1.0 / norm(f)) * f), 0.0, 1e-12);
  }
  // With a crease above 90° the box's edges are smoothed: a corner normal leaves its face.
  const auto blunt = corner_normals(box, 100.0);
  EXPECT_GT(norm(blunt[0][0] - corners[0][0]), 0.1);
  EXPECT_THROW(corner_normals(box, 0.0), ParameterError);
}

}  // namespace
}  // namespace nlgeo
