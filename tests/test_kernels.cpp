// Interaction kernels ζ (eq. 1, 7) and SPH kernels W (eq. 7a): normalisation in every dimension,
// ζ = −rW′, the scaling (7c), the exact quintic constants against the paper's misprint, Example 2's
// coefficient, and positivity of the sign-changing kernel's operator. Oracles are independent
// Gauss–Legendre and polar quadratures written here, not the library's.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <numbers>
#include <string>
#include <vector>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/kernels.hpp>

namespace nlgeo {
namespace {

constexpr double pi = std::numbers::pi;
constexpr std::array<KernelKind, 5> kAllKinds{KernelKind::constant, KernelKind::linear, KernelKind::gaussian, KernelKind::quintic,
                                              KernelKind::sign_changing};
constexpr std::array<KernelKind, 3> kSphKinds{KernelKind::linear, KernelKind::gaussian, KernelKind::quintic};

/// 16-point Gauss–Legendre rule on [−1, 1].
struct Rule {
  std::vector<double> x, w;
};

Rule gauss_legendre(int n) {
  Rule rule;
  for (int i = 0; i < n; ++i) {
    double x = std::cos(pi * (i + 0.75) / (n + 0.5));
    double dp = 0.0;
    for (int it = 0; it < 60; ++it) {
      double p0 = 1.0, p1 = x;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2 * k - 1) * x * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (x * p1 - p0) / (x * x - 1.0);
      x -= p1 / dp;
    }
    rule.x.push_back(x);
    rule.w.push_back(2.0 / ((1.0 - x * x) * dp * dp));
  }
  return rule;
}

/// ∫_a^b f, composite Gauss–Legendre on `pieces` panels between each pair of `cuts` (a, ..., b).
double integrate(const std::vector<double>& cuts, int pieces, const std::function<double(double)>& f) {
  static const Rule rule = gauss_legendre(16);
  double sum = 0.0;
  for (std::size_t e = 0; e + 1 < cuts.size(); ++e) {
    const double h = (cuts[e + 1] - cuts[e]) / pieces;
    for (int p = 0; p < pieces; ++p) {
      const double a = cuts[e] + p * h;
      for (std::size_t i = 0; i < rule.x.size(); ++i) sum += 0.5 * h * rule.w[i] * f(a + 0.5 * h * (rule.x[i] + 1.0));
    }
  }
  return sum;
}

/// Cuts of (0, 1) at the kernel's breakpoints.
std::vector<double> cuts_of(const Kernel& k) {
  std::vector<double> cuts{0.0};
  for (const double b : k.breakpoints()) cuts.push_back(b);
  cuts.push_back(1.0);
  return cuts;
}

/// |S^{d−1}| ∫_0^1 f(r) r^{d−1} dr: ∫_{B_1} f(|x|) dx.
double ball_integral(const Kernel& k, const std::function<double(double)>& f) {
  const int d = k.dimension();
  return unit_sphere_area(d) * integrate(cuts_of(k), 16, [&](double r) { return f(r) * std::pow(r, d - 1); });
}

/// Example 3's spline g(q) on q ∈ [0, 3), written out from the paper.
double spline(double q) {
  if (q >= 3.0) return 0.0;
  double g = std::pow(3.0 - q, 5);
  if (q < 2.0) g -= 6.0 * std::pow(2.0 - q, 5);
  if (q < 1.0) g += 15.0 * std::pow(1.0 - q, 5);
  return g;
}

TEST(Kernels, InteractionKernelsIntegrateToTheDimension) {
  // eq. (1), for every kernel in d = 1, 2, 3, by an independent radial quadrature.
  for (const KernelKind kind : kAllKinds) {
    for (int d = 1; d <= 3; ++d) {
      const Kernel k(kind, d);
      const double mass = ball_integral(k, [&](double r) { return k.value(r); });
      EXPECT_NEAR(mass, d, 1e-12 * d) << to_string(kind) << " d = " << d;
      EXPECT_NEAR(interaction_mass(k), d, 1e-12 * d) << to_string(kind) << " d = " << d;
    }
  }
}

TEST(Kernels, SphKernelsIntegrateToOne) {
  // eq. (7a).
  for (const KernelKind kind : kSphKinds) {
    for (int d = 1; d <= 3; ++d) {
      const Kernel k(kind, d);
      ASSERT_TRUE(k.has_sph());
      EXPECT_NEAR(ball_integral(k, [&](double r) { return k.sph(r); }), 1.0, 1e-12) << to_string(kind) << " d = " << d;
    }
  }
  for (const KernelKind kind : {KernelKind::constant, KernelKind::sign_changing}) {
    const Kernel k(kind, 2);
    EXPECT_FALSE(k.has_sph());
    EXPECT_THROW(k.sph(0.5), ParameterError);
    EXPECT_THROW(k.sph_derivative(0.5), ParameterError);
  }
}

TEST(Kernels, InteractionKernelIsMinusRTimesTheSphDerivative) {
  // eq. (7b): ζ = −rW′, and W′ is the derivative of W (central differences away from the
  // quintic's breakpoints, where W is only C⁴ anyway).
  for (const KernelKind kind : kSphKinds) {
    for (int d = 1; d <= 3; ++d) {
      const Kernel k(kind, d);
      for (int i = 1; i < 100; ++i) {
        const double r = i / 100.0 + 0.003;
        if (r >= 1.0) continue;
        EXPECT_NEAR(k.value(r), -r * k.sph_derivative(r), 1e-14 * std::abs(k.value(r))) << to_string(kind) << " " << r;
        const double step = 1e-5;
        const double fd = (k.sph(r + step) - k.sph(r - step)) / (2.0 * step);
        EXPECT_NEAR(k.sph_derivative(r), fd, 1e-8 * std::abs(k.sph_derivative(0.5))) << to_string(kind) << " d = " << d << " r = " << r;
      }
    }
  }
}

TEST(Kernels, DerivedKernelIntegratesToTheDimensionByParts) {
  // ∫_{B_1} −rW′ = −|S| [r^d W]_0^1 + d ∫_{B_1} W = d: needs W(1⁻) = 0, which holds for the shifted
  // Gaussian (a plain cut would lose |S| c e^{−1/σ²}, about 1e-4 of the mass here).
  for (const KernelKind kind : kSphKinds) {
    for (int d = 1; d <= 3; ++d) {
      const Kernel k(kind, d);
      EXPECT_NEAR(k.sph(1.0 - 1e-12), 0.0, 1e-10) << to_string(kind);
      const double by_parts = ball_integral(k, [&](double r) { return -r * k.sph_derivative(r); });
      EXPECT_NEAR(by_parts, d, 1e-12 * d) << to_string(kind) << " d = " << d;
    }
  }
  // The plain cut Gaussian's boundary term, which the shift removes, is not negligible at 1e-12.
  const Kernel g(KernelKind::gaussian, 3);
  const double sigma = g.options().gaussian_width;
  const double plain_mass = ball_integral(g, [&](double r) { return std::exp(-r * r / (sigma * sigma)); });
  EXPECT_GT(unit_sphere_area(3) * std::exp(-1.0 / (sigma * sigma)) / plain_mass, 1e-5);
}

TEST(Kernels, GaussianNormalisationIsExactForEveryWidth) {
  // The closed form through erf / γ(d/2, ·) against quadrature, across the allowed widths.
  for (const double sigma : {0.1, 0.25, 0.5, 1.0, 2.0}) {
    for (int d = 1; d <= 3; ++d) {
      const Kernel k(KernelKind::gaussian, d, {.gaussian_width = sigma});
      EXPECT_NEAR(ball_integral(k, [&](double r) { return k.sph(r); }), 1.0, 1e-12) << sigma << " d = " << d;
      EXPECT_NEAR(ball_integral(k, [&](double r) { return k.value(r); }), d, 1e-12 * d) << sigma << " d = " << d;
    }
  }
}

TEST(Kernels, QuinticHasTheExactSplineConstantsForSupportThreeH) {
  // docs/design.md section 2, item 2: for support 3h the exact constants are 1/(120h), 7/(478πh²), 1/(120πh³).
  // On the unit ball δ = 3h, so h = 1/3 and c_d = constant(h = 1/3) = 3^d × constant(h = 1).
  const std::array<double, 3> exact_h1{1.0 / 120.0, 7.0 / (478.0 * pi), 1.0 / (120.0 * pi)};
  for (int d = 1; d <= 3; ++d) {
    const Kernel k(KernelKind::quintic, d);
    const double h = 1.0 / 3.0;
    EXPECT_NEAR(k.normalisation(), exact_h1[static_cast<std::size_t>(d - 1)] / std::pow(h, d), 1e-15) << d;
    // And the scaling (7c) turns it into the support-3h kernel of the paper's reference [1]:
    // W^δ(r) = C_d(h) g(r/h) with δ = 3h, for a world-unit h.
    const double hw = 0.01;
    for (const double r : {0.0, 0.004, 0.01, 0.013, 0.02, 0.027, 0.0299, 0.03, 0.05}) {
      const double expected = exact_h1[static_cast<std::size_t>(d - 1)] / std::pow(hw, d) * spline(r / hw);
      EXPECT_NEAR(k.scaled_sph(r, 3.0 * hw), expected, 1e-12 * std::abs(expected) + 1e-9) << "d = " << d << " r = " << r;
    }
  }
  EXPECT_EQ(Kernel(KernelKind::quintic, 1).breakpoints(), (std::vector<double>{1.0 / 3.0, 2.0 / 3.0}));
}

TEST(Kernels, PrintedExample3ConstantIsNotTheOneDimensionalConstant) {
  // Example 3 prints W^ε = 81/(359πε) · g(3r/ε) for a 1D problem. docs/design.md section 2, item 2: that is
  // (Morris's approximation 3/(359πh³) of) the 3D constant, 27 × 1/(120π) = 9/(40π), with ε³
  // printed as ε. The exact 1D constant on the unit ball is 1/40.
  const double printed = 81.0 / (359.0 * pi);
  const double one_d = Kernel(KernelKind::quintic, 1).normalisation();
  const double three_d = Kernel(KernelKind::quintic, 3).normalisation();
  EXPECT_GT(std::abs(printed - one_d) / one_d, 0.01);
  EXPECT_LT(std::abs(printed - three_d) / three_d, 0.005);
  // Used in 1D the printed kernel would carry mass ≈ 2.87, not 1.
  const Kernel k1(KernelKind::quintic, 1);
  const double printed_mass = ball_integral(k1, [&](double r) { return printed * spline(3.0 * r); });
  EXPECT_GT(printed_mass, 2.8);
}

TEST(Kernels, LinearKernelIsExampleTwosNormalisedToTheDimension) {
  // docs/design.md section 2, item 5: Example 2's ζ = (6/π) r(1 − r) integrates to 1 over the unit disc; eq. (1)
  // needs 2, so the 2D kernel is (12/π) r(1 − r).
  const Kernel k(KernelKind::linear, 2);
  EXPECT_NEAR(k.normalisation(), 12.0 / pi, 1e-15);
  for (const double r : {0.1, 0.5, 0.9}) EXPECT_NEAR(k.value(r), 12.0 / pi * r * (1.0 - r), 1e-15);
  EXPECT_NEAR(ball_integral(k, [](double r) { return 6.0 / pi * r * (1.0 - r); }), 1.0, 1e-13);
  EXPECT_NEAR(Kernel(KernelKind::linear, 1).normalisation(), 3.0, 1e-15);
  EXPECT_NEAR(Kernel(KernelKind::linear, 3).normalisation(), 15.0 / pi, 1e-15);
}

TEST(Kernels, SecondMomentIsOneForEveryNormalisedKernel) {
  // m₂ = ∫ ζ x_1²/|x|² = (1/d) ∫ ζ = 1: the library value, and an explicit angular quadrature in
  // polar (2D: trapezoid in θ) and spherical (3D: Gauss in μ = cos θ) coordinates.
  const Rule mu_rule = gauss_legendre(16);
  for (const KernelKind kind : kAllKinds) {
    for (int d = 1; d <= 3; ++d) {
      const Kernel k(kind, d);
      EXPECT_NEAR(second_moment(k), 1.0, 1e-12) << to_string(kind) << " d = " << d;
      double angular = 0.0;  // ∫_{S^{d−1}} θ_1² dθ
      if (d == 1) angular = 2.0;
      if (d == 2) {
        const int n = 64;
        for (int i = 0; i < n; ++i) angular += std::pow(std::cos(2.0 * pi * i / n), 2) * 2.0 * pi / n;
      }
      if (d == 3)
        for (std::size_t i = 0; i < mu_rule.x.size(); ++i) angular += 2.0 * pi * mu_rule.w[i] * mu_rule.x[i] * mu_rule.x[i];
      const double radial = integrate(cuts_of(k), 16, [&](double r) { return k.value(r) * std::pow(r, d - 1); });
      EXPECT_NEAR(angular * radial, 1.0, 1e-12) << to_string(kind) << " d = " << d;
    }
  }
}

/// λ(k) by brute force: 1D directly, 2D polar with the trapezoid rule in θ, 3D in (r, μ).
double symbol_oracle(const Kernel& k, double wave) {
  const int d = k.dimension();
  const std::vector<double> cuts = cuts_of(k);
  const int pieces = 16 + static_cast<int>(wave);
  if (d == 1) return 2.0 * integrate(cuts, pieces, [&](double r) { return k.value(r) * (1.0 - std::cos(wave * r)) / (r * r); });
  if (d == 2)
    return integrate(cuts, pieces, [&](double r) {
      const int n = 128 + 4 * static_cast<int>(wave);
      double s = 0.0;
      for (int i = 0; i < n; ++i) s += (1.0 - std::cos(wave * r * std::cos(2.0 * pi * (i + 0.5) / n))) * 2.0 * pi / n;
      return k.value(r) * s / r;
    });
  return integrate(cuts, pieces, [&](double r) {
    const std::vector<double> mu_cuts{-1.0, 1.0};
    const double s = integrate(mu_cuts, 2 + static_cast<int>(wave), [&](double mu) { return 1.0 - std::cos(wave * r * mu); });
    return 2.0 * pi * k.value(r) * s;
  });
}

TEST(Kernels, FourierSymbolMatchesBruteForceAndTendsToHalfTheWavenumberSquared) {
  for (const KernelKind kind : kAllKinds) {
    for (int d = 1; d <= 3; ++d) {
      const Kernel k(kind, d);
      for (const double wave : {0.5, 3.0, 20.0}) {
        const double oracle = symbol_oracle(k, wave);
        EXPECT_NEAR(fourier_symbol(k, wave), oracle, 1e-9 * std::abs(oracle)) << to_string(kind) << " d = " << d << " k = " << wave;
      }
      // λ = m₂ k²/2 + O(k⁴): the operator tends to Δ.
      const double wave = 1e-3;
      EXPECT_NEAR(fourier_symbol(k, wave) / (wave * wave), 0.5, 1e-6) << to_string(kind) << " d = " << d;
      EXPECT_EQ(fourier_symbol(k, 0.0), 0.0);
    }
  }
}

TEST(Kernels, SignChangingKernelIsNegativeNearTheEdgeYetItsOperatorIsPositive) {
  // Section 2.3, ref [14]: ζ changes sign inside the ball, ∫ζ = d, m₂ > 0, and the Fourier symbol
  // of −L_δ stays positive for every wavenumber tried, across the allowed range of α.
  for (int d = 1; d <= 3; ++d) {
    const double upper = (d + 2.0) / d;
    for (const double alpha : {1.05, 1.25, 0.5 * (1.0 + upper), upper - 0.01}) {
      const Kernel k(KernelKind::sign_changing, d, {.sign_change_alpha = alpha});
      EXPECT_GT(k.value(0.0), 0.0);
      EXPECT_LT(k.value(0.999), 0.0) << d << " " << alpha;
      EXPECT_NEAR(k.value(1.0 / std::sqrt(alpha)), 0.0, 1e-12 * k.normalisation());
      EXPECT_NEAR(ball_integral(k, [&](double r) { return k.value(r); }), d, 1e-12 * d);
      EXPECT_GT(second_moment(k), 0.0);
      double worst = 1e300;
      for (double wave = 0.25; wave <= 1000.0; wave += wave < 100.0 ? 0.5 : 50.0)
        worst = std::min(worst, fourier_symbol(k, wave) / std::min(wave * wave, 1.0));
      EXPECT_GT(worst, 0.1) << "d = " << d << " alpha = " << alpha;
    }
  }
}

TEST(Kernels, ScaledKernelsFollowEquation7c) {
  const double delta = 0.3;
  for (const KernelKind kind : kAllKinds) {
    for (int d = 1; d <= 3; ++d) {
      const Kernel k(kind, d);
      for (const double r : {0.0, 0.05, 0.15, 0.29}) {
        EXPECT_DOUBLE_EQ(k.scaled_value(r, delta), k.value(r / delta) / std::pow(delta, d));
        if (k.has_sph()) {
          EXPECT_DOUBLE_EQ(k.scaled_sph(r, delta), k.sph(r / delta) / std::pow(delta, d));
          // (7e): (x − y)·∇_x W^δ = r dW^δ/dr = −ζ_δ.
          EXPECT_NEAR(r * k.scaled_sph_derivative(r, delta), -k.scaled_value(r, delta), 1e-12 * k.scaled_value(0.1, delta));
        }
      }
      EXPECT_EQ(k.scaled_value(delta, delta), 0.0);
      EXPECT_EQ(k.scaled_value(1.5 * delta, delta), 0.0);
      // ∫ ζ_δ = d still.
      std::vector<double> cuts{0.0};
      for (const double b : k.breakpoints()) cuts.push_back(b * delta);
      cuts.push_back(delta);
      const double mass =
          unit_sphere_area(d) * integrate(cuts, 16, [&](double r) { return k.scaled_value(r, delta) * std::pow(r, d - 1); });
      EXPECT_NEAR(mass, d, 1e-12 * d) << to_string(kind) << " d = " << d;
    }
  }
}

TEST(Kernels, ConstantKernelIsNormalisedToTheDimension) {
  // eq. (1): ∫_{B_1} ζ = d, checked by the radial integral |S^{d−1}| ∫_0^1 ζ(r) r^{d−1} dr.
  for (int d = 1; d <= 3; ++d) {
    const int n = 100000;
    double sum = 0.0;
    for (int i = 0; i < n; ++i) {
      const double r = (i + 0.5) / n;
      sum += constant_kernel(d, r) * std::pow(r, d - 1);
    }
    EXPECT_NEAR(unit_sphere_area(d) * sum / n, static_cast<double>(d), 1e-8) << "d = " << d;
    EXPECT_EQ(constant_kernel(d, 0.5), Kernel(KernelKind::constant, d).value(0.5));
    EXPECT_EQ(constant_kernel(d, 1.0), 0.0);
  }
  EXPECT_THROW(unit_ball_volume(4), ParameterError);
}

TEST(Kernels, NamesRoundTripAndBadInputThrowsParameterError) {
  for (const KernelKind kind : kAllKinds) EXPECT_EQ(parse_kernel_kind(to_string(kind)), kind);
  EXPECT_EQ(make_kernel("quintic", 3).kind(), KernelKind::quintic);
  EXPECT_EQ(make_kernel("sign-changing", 2).dimension(), 2);
  try {
    make_kernel("cubic", 2);
    ADD_FAILURE() << "no throw for an unknown name";
  } catch (const ParameterError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("cubic"), std::string::npos) << message;
    for (const KernelKind kind : kAllKinds) EXPECT_NE(message.find(to_string(kind)), std::string::npos) << message;
  }
  EXPECT_THROW(make_kernel("Quintic", 1), ParameterError);
  EXPECT_THROW(make_kernel("quintic", 0), ParameterError);
  EXPECT_THROW(make_kernel("quintic", 4), ParameterError);
  EXPECT_THROW(Kernel(KernelKind::gaussian, 2, {.gaussian_width = 0.0}), ParameterError);
  EXPECT_THROW(Kernel(KernelKind::gaussian, 2, {.gaussian_width = std::nan("")}), ParameterError);
  EXPECT_THROW(Kernel(KernelKind::sign_changing, 3, {.sign_change_alpha = 1.0}), ParameterError);
  EXPECT_THROW(Kernel(KernelKind::sign_changing, 3, {.sign_change_alpha = 5.0 / 3.0}), ParameterError);
  EXPECT_NO_THROW(Kernel(KernelKind::sign_changing, 1, {.sign_change_alpha = 2.5}));
  const Kernel k(KernelKind::quintic, 2);
  EXPECT_THROW(k.value(-0.1), ParameterError);
  EXPECT_THROW(k.value(std::nan("")), ParameterError);
  EXPECT_THROW(k.scaled_value(0.1, 0.0), ParameterError);
  EXPECT_THROW(k.scaled_sph(0.1, -1.0), ParameterError);
  EXPECT_THROW(fourier_symbol(k, -1.0), ParameterError);
}

}  // namespace
}  // namespace nlgeo
