// The interior stencil of the nonlocal operator: its offsets, its second moment, and exactness on
// quadratics with the moment correction (asymptotic compatibility, docs/design.md section 6).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/kernels.hpp>
#include <nlgeo/nonlocal/stencil.hpp>

namespace nlgeo {
namespace {

constexpr double pi = std::numbers::pi;

/// ζ = d/|B_1| on the closed unit ball: ∫ ζ = d (eq. 1).
std::function<double(double)> constant_zeta(int d) {
  const double ball = d == 1 ? 2.0 : d == 2 ? pi : 4.0 * pi / 3.0;
  return [d, ball](double r) { return r <= 1.0 ? d / ball : 0.0; };
}

TEST(Stencil, OffsetsAreTheSymmetricIntegerPointsInsideTheHorizon) {
  // δ = 3h: 6 (1D), 28 (2D) and 122 (3D) lattice points with 0 < |o| ≤ 3 (the issue's "122
  // neighbours"); a kernel vanishing at r = δ drops the ones on the sphere.
  const int expected[] = {6, 28, 122};
  for (int d = 1; d <= 3; ++d) {
    const Stencil s = build_stencil({.dimension = d, .spacing = 0.1, .horizon = 0.3, .moment_correction = true}, constant_zeta(d));
    EXPECT_EQ(s.offsets.size(), static_cast<std::size_t>(expected[d - 1])) << "d = " << d;
    for (const StencilOffset& o : s.offsets) {
      bool mirrored = false;
      for (const StencilOffset& m : s.offsets)
        mirrored |= m.offset[0] == -o.offset[0] && m.offset[1] == -o.offset[1] && m.offset[2] == -o.offset[2] && m.weight == o.weight;
      EXPECT_TRUE(mirrored);
      if (d < 3) {
        EXPECT_EQ(o.offset[2], 0);
      }
      if (d < 2) {
        EXPECT_EQ(o.offset[1], 0);
      }
    }
  }
}

TEST(Stencil, MomentCorrectedStencilIsExactOnQuadratics) {
  // u = a·x² + b·y² + c·z² + e·xy + linear: Δu = 2(a + b + c) in every dimension used.
  const auto u = [](const std::array<double, 3>& p) {
    return 1.5 * p[0] * p[0] - 0.7 * p[1] * p[1] + 2.0 * p[2] * p[2] + 0.9 * p[0] * p[1] + 3.0 * p[0] - p[2] + 4.0;
  };
  const double laplacian[] = {2.0 * 1.5, 2.0 * (1.5 - 0.7), 2.0 * (1.5 - 0.7 + 2.0)};
  for (int d = 1; d <= 3; ++d) {
    for (double ratio : {1.5, 2.0, 3.0, 4.5}) {
      const double h = 0.05;
      const Stencil s = build_stencil({.dimension = d, .spacing = h, .horizon = ratio * h, .moment_correction = true}, constant_zeta(d));
      const std::array<double, 3> x{0.3, d >= 2 ? -0.2 : 0.0, d >= 3 ? 0.1 : 0.0};
      EXPECT_NEAR(apply_stencil(s, u, x), laplacian[d - 1], 1e-9) << "d = " << d << ", delta/h = " << ratio;
    }
  }
}

TEST(Stencil, PlainQuadratureConvergesToTheWrongDiffusionCoefficientAtFixedRatio) {
  // Without the correction, L_δ u → m Δu with m the discrete second moment, which does not tend
  // to 1 as h → 0 at fixed δ/h (the paper's warning, section 1, ref [12]); it does as δ/h → ∞.
  const auto u = [](const std::array<double, 3>& p) { return p[0] * p[0] + p[1] * p[1] + p[2] * p[2]; };
  for (double ratio : {3.0, 6.0, 12.0, 24.0}) {
    double moment_at_ratio = 0.0;
    for (double h : {0.1, 0.01}) {
      const Stencil s = build_stencil({.dimension = 3, .spacing = h, .horizon = ratio * h, .moment_correction = false}, constant_zeta(3));
      const double lu = apply_stencil(s, u, {0.2, 0.1, -0.3});
      EXPECT_NEAR(lu, 6.0 * s.second_moment, 1e-9 * 6.0);  // the computed coefficient is m, not 1
      if (moment_at_ratio != 0.0) {
        EXPECT_NEAR(s.second_moment, moment_at_ratio, 1e-12);  // independent of h
      }
      moment_at_ratio = s.second_moment;
    }
    const double error = std::abs(moment_at_ratio - 1.0);
    RecordProperty("moment_error_delta_over_h_" + std::to_string(static_cast<int>(ratio)), std::to_string(error));
    if (ratio == 3.0) {
      EXPECT_GT(error, 1e-2) << "at delta = 3h the plain quadrature is visibly off";
    }
    // Midpoint quadrature of a kernel with a jump at r = δ: the error is O(h/δ), oscillating with
    // the lattice (measured error: 7.9e-2, 2.1e-2, 1.2e-2, 2.2e-3 for δ/h = 3, 6, 12, 24).
    EXPECT_LT(error * ratio, 1.0) << "delta/h = " << ratio;
  }
}

TEST(Stencil, EveryKernelsPlainQuadratureMissesTheDiffusionCoefficientAtDeltaThreeH) {
  // The moment correction's headline comparison at its coarse end: at δ = 3h the uncorrected stencil's
  // coefficient m differs from 1 by a kernel-dependent amount that no refinement at fixed δ/h
  // removes; the corrected stencil has m = 1 by construction.
  for (const char* name : {"constant", "linear", "gaussian", "quintic", "sign-changing"}) {
    for (int d = 1; d <= 3; ++d) {
      const Kernel kernel = make_kernel(name, d);
      const auto zeta = [&kernel](double r) { return kernel.value(r); };
      const Stencil plain = build_stencil({.dimension = d, .spacing = 0.01, .horizon = 0.03, .moment_correction = false}, zeta);
      const Stencil fine = build_stencil({.dimension = d, .spacing = 0.001, .horizon = 0.03, .moment_correction = false}, zeta);
      RecordProperty(std::string(name) + "_d" + std::to_string(d) + "_moment_at_3h", std::to_string(plain.second_moment));
      // As δ/h grows the midpoint rule converges to the exact moment 1 (eq. 1 normalisation).
      EXPECT_LT(std::abs(fine.second_moment - 1.0), std::abs(plain.second_moment - 1.0) + 1e-12) << name << " d=" << d;
      // Kernels with a jump at r = 1 (constant, sign-changing) converge at O(h/δ) = 1/30 here.
      EXPECT_NEAR(fine.second_moment, 1.0, 1.5 * 0.001 / 0.03) << name << " d=" << d;
      const Stencil corrected = build_stencil({.dimension = d, .spacing = 0.01, .horizon = 0.03, .moment_correction = true}, zeta);
      double m = 0.0;
      for (const StencilOffset& o : corrected.offsets) m += o.weight * (o.offset[0] * 0.01) * (o.offset[0] * 0.01);
      EXPECT_NEAR(m, 1.0, 1e-12) << name << " d=" << d;
    }
  }
}

TEST(Stencil, RejectsAHorizonWithoutNeighbours) {
  EXPECT_THROW(build_stencil({.dimension = 3, .spacing = 0.1, .horizon = 0.05, .moment_correction = true}, constant_zeta(3)),
               ParameterError);
  EXPECT_THROW(build_stencil({.dimension = 4, .spacing = 0.1, .horizon = 0.3, .moment_correction = true}, constant_zeta(3)),
               ParameterError);
  EXPECT_THROW(build_stencil({.dimension = 2, .spacing = 0.0, .horizon = 0.3, .moment_correction = true}, constant_zeta(2)),
               ParameterError);
}

}  // namespace
}  // namespace nlgeo
