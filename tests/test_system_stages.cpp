// build_system's stages one at a time (nonlocal/system_builder): each stage's own contract, checked
// on the state it leaves, against exact identities or the order theory gives.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/system_builder.hpp>

namespace nlgeo {
namespace {

BoundaryCondition robin() {
  BoundaryCondition bc;
  bc.kind = BoundaryKind::robin;
  bc.alpha = 1.0;
  bc.ambient = [](const Vec3& p, const Vec3&, double) { return p[0]; };
  return bc;
}

ProblemSpec spec_at(double h, Formulation formulation = Formulation::vc_local) {
  ProblemSpec spec;
  spec.formulation = formulation;
  spec.spacing = h;
  spec.horizon = 3.0 * h;
  spec.boundary = {robin()};
  return spec;
}

/// Runs the stages up to and including `last` (1: select_points … 6: average_nonlocally).
void run_stages(SystemBuilder& b, int last) {
  if (last >= 1) b.select_points();
  if (last >= 2) b.build_operator();
  if (last >= 3) b.locate_points();
  if (last >= 4) b.correct_tangential_moments();
  if (last >= 5) b.build_layer();
  if (last >= 6) b.average_nonlocally();
}

double inside_volume(const System& sys) {
  double v = 0.0;
  for (std::size_t a = 0; a < sys.size(); ++a)
    if (sys.inside[a]) v += sys.points.volume[a];
  return v;
}

/// Each row's tangential second moment m_T from the operator itself: M2 = L(x_a x_b) − x_a L(x_b)
/// − x_b L(x_a) = Σ_j ψ_ij W_ij dx dxᵀ, which is 2 I in the interior (ψ = 2 for κ = 1).
std::vector<double> tangential_moments(const System& sys, const StencilOperator& op) {
  const std::size_t n = sys.size();
  std::array<std::vector<double>, 3> x, lx;
  for (std::size_t k = 0; k < 3; ++k) {
    x[k].resize(n);
    for (std::size_t a = 0; a < n; ++a) x[k][a] = sys.points.nodes.position(a)[k];
    op.apply(x[k], lx[k]);
  }
  std::array<std::array<std::vector<double>, 3>, 3> m;
  std::vector<double> xx(n), lxx;
  for (std::size_t p = 0; p < 3; ++p)
    for (std::size_t q = p; q < 3; ++q) {
      for (std::size_t a = 0; a < n; ++a) xx[a] = x[p][a] * x[q][a];
      op.apply(xx, lxx);
      m[p][q].resize(n);
      for (std::size_t a = 0; a < n; ++a) m[p][q][a] = lxx[a] - x[p][a] * lx[q][a] - x[q][a] * lx[p][a];
    }
  std::vector<double> m_t(n);
  for (std::size_t a = 0; a < n; ++a) {
    double trace = 0.0, normal = 0.0;
    for (std::size_t p = 0; p < 3; ++p)
      for (std::size_t q = 0; q < 3; ++q) {
        const double v = m[std::min(p, q)][std::max(p, q)][a];
        if (p == q) trace += v;
        normal += sys.normal[a][p] * v * sys.normal[a][q];
      }
    m_t[a] = (trace - normal) / 4.0;
  }
  return m_t;
}

TEST(SystemStages, StagesRunOnceAndInOrder) {
  const auto ball = make_ball({0, 0, 0}, 0.5);
  const Domain domain = analytic_domain(*ball);
  const ProblemSpec spec = spec_at(1.0 / 12);
  SystemBuilder b(domain, spec);
  EXPECT_THROW(b.build_layer(), ParameterError);
  EXPECT_THROW(b.take(), ParameterError);
  b.select_points();
  EXPECT_THROW(b.select_points(), ParameterError);
  run_stages(b, 0);
  b.build_operator();
  b.locate_points();
  b.correct_tangential_moments();
  b.build_layer();
  b.average_nonlocally();
  const System sys = b.take();
  EXPECT_GT(sys.size(), 0U);
  EXPECT_THROW(b.take(), ParameterError);
}

TEST(SystemStages, SelectPointsCutCellsGiveTheVolumeToSecondOrder) {
  // Σ V over Ω's points → |Ω| = π/6 with the planar cut cells: the error falls ≥ 3× per halving.
  const auto ball = make_ball({0, 0, 0}, 0.5);
  const Domain domain = analytic_domain(*ball);
  std::vector<double> error;
  for (double h : {1.0 / 16, 1.0 / 32}) {
    const ProblemSpec spec = spec_at(h);
    SystemBuilder b(domain, spec);
    b.select_points();
    const System& sys = b.system();
    error.push_back(std::abs(inside_volume(sys) - ball->volume()) / ball->volume());
    for (std::size_t a = 0; a < sys.size(); ++a) {
      ASSERT_LT(sys.s[a], 0.5 * std::sqrt(3.0) * h) << "a point whose cell misses Ω";
      ASSERT_FALSE(sys.fixed[a]) << "a fixed point without value data";
    }
    ASSERT_TRUE(sys.kappa.empty() && !sys.op) << "select_points built more than the points";
  }
  EXPECT_LT(error[0], 1e-2);  // measured 4.0e-3
  EXPECT_GT(error[0] / error[1], 3.0) << error[0] << " → " << error[1];
}

TEST(SystemStages, SelectPointsFixesExactlyTheValueCollar) {
  const auto ball = make_ball({0, 0, 0}, 0.5);
  const Domain domain = analytic_domain(*ball);
  ProblemSpec spec = spec_at(1.0 / 16);
  spec.boundary[0].kind = BoundaryKind::value;
  spec.boundary[0].value = [](const Vec3& p, const Vec3&, double) { return p[0]; };
  SystemBuilder b(domain, spec);
  b.select_points();
  const System& sys = b.system();
  std::size_t collar = 0;
  for (std::size_t a = 0; a < sys.size(); ++a) {
    EXPECT_EQ(sys.fixed[a] != 0, sys.s[a] >= 0.0) << "point " << a << " at s = " << sys.s[a];
    EXPECT_LT(sys.s[a], spec.horizon + spec.spacing);
    collar += sys.fixed[a] ? 1U : 0U;
  }
  EXPECT_EQ(collar, sys.fixed_count);
  EXPECT_GT(collar, 0U);
}

TEST(SystemStages, BuildOperatorConservesAndIsExactForQuadraticsInside) {
  // L 1 = 0 and Σ V L u = 0 (exact identities, to round-off); rows deeper than δ reproduce
  // ∇·(κ ∇u) for u = |x|² (= 6 κ) to round-off with the moment correction.
  const auto ball = make_ball({0, 0, 0}, 0.5);
  const Domain domain = analytic_domain(*ball);
  ProblemSpec spec = spec_at(1.0 / 16);
  spec.kappa = [](const Vec3&) { return 2.5; };
  spec.tangential_correction = false;  // with it, the correction stage builds the operator
  SystemBuilder b(domain, spec);
  b.select_points();
  b.build_operator();
  const System& sys = b.system();
  const std::size_t n = sys.size();
  std::vector<double> one(n, 1.0), r2(n), u(n), out;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (std::size_t a = 0; a < n; ++a) {
    const Vec3 x = sys.points.nodes.position(a);
    r2[a] = dot(x, x);
    u[a] = uniform(rng);
  }
  double scale = 0.0;
  for (double d : sys.op->diagonal()) scale = std::max(scale, std::abs(d));
  sys.op->apply(one, out);
  for (std::size_t a = 0; a < n; ++a) ASSERT_LT(std::abs(out[a]), 1e-12 * scale) << "row " << a;
  EXPECT_LT(std::abs(sys.op->mass_of_apply(u)), 1e-12 * scale * inside_volume(sys));
  sys.op->apply(r2, out);
  int deep = 0;
  for (std::size_t a = 0; a < n; ++a)
    if (-sys.s[a] > spec.horizon + spec.spacing) {
      ++deep;
      ASSERT_NEAR(out[a], 6.0 * 2.5, 1e-9 * 6.0 * 2.5) << "row " << a;
    }
  EXPECT_GT(deep, 100);
}

TEST(SystemStages, LocatePointsCountsTheBoxFacesWithinTheHorizon) {
  // Inside the box [−½, ½]³, face k is within δ of x when ½ − |x_k| < δ: location is that count
  // (0 interior, 1 face, 2 edge, 3 corner).
  const auto box = make_box({-0.5, -0.5, -0.5}, {0.5, 0.5, 0.5});
  const Domain domain = analytic_domain(*box);
  const ProblemSpec spec = spec_at(1.0 / 16);
  SystemBuilder b(domain, spec);
  run_stages(b, 3);
  const System& sys = b.system();
  std::array<int, 4> seen{};
  for (std::size_t a = 0; a < sys.size(); ++a) {
    if (sys.s[a] >= 0.0) continue;
    const Vec3 x = sys.points.nodes.position(a);
    int near = 0;
    for (std::size_t k = 0; k < 3; ++k) near += 0.5 - std::abs(x[k]) < spec.horizon ? 1 : 0;
    ASSERT_EQ(static_cast<int>(sys.location[a]), near) << "point (" << x[0] << ", " << x[1] << ", " << x[2] << ")";
    ++seen[static_cast<std::size_t>(near)];
  }
  for (int k = 0; k < 4; ++k) EXPECT_GT(seen[static_cast<std::size_t>(k)], 0) << "no point at location " << k;
}

TEST(SystemStages, TangentialCorrectionMakesEveryBoundaryRowsMomentTheInteriors) {
  // Truncated rows see m_T < 1 before the stage; after it, every row within δ that the bounds
  // [¼, 4] do not hold has m_T = 1 to the fixed point's tolerance (changes below 1e-6 in c), and
  // rows deeper than 2δ (no scaled neighbour) keep the interior's exact moment.
  const auto ball = make_ball({0, 0, 0}, 0.5);
  const Domain domain = analytic_domain(*ball);
  const ProblemSpec spec = spec_at(1.0 / 16);
  SystemBuilder b(domain, spec);
  run_stages(b, 3);
  // The correction builds the operator, with the scaled coefficient; before it, there is none.
  ASSERT_FALSE(b.system().op) << "build_operator built an operator the tangential correction replaces";
  const std::vector<double> before = tangential_moments(b.system(), StencilOperator(b.system().points, b.system().stencil));
  b.correct_tangential_moments();
  const System& sys = b.system();
  const std::vector<double> after = tangential_moments(sys, *sys.op);
  EXPECT_LT(sys.tangential_passes, 40) << "the fixed point did not settle";
  double lowest_before = 1.0, worst_after = 0.0;
  int rows = 0;
  for (std::size_t a = 0; a < sys.size(); ++a) {
    if (-sys.s[a] > spec.horizon) {  // not scaled; deeper than 2δ no scaled neighbour either
      ASSERT_EQ(sys.layer_scale[a], 1.0);
      if (-sys.s[a] > 2.0 * spec.horizon) {
        ASSERT_NEAR(after[a], 1.0, 1e-10) << "an interior row moved";
      }
      continue;
    }
    lowest_before = std::min(lowest_before, before[a]);
    if (sys.layer_scale[a] <= 0.25 || sys.layer_scale[a] >= 4.0) continue;
    worst_after = std::max(worst_after, std::abs(after[a] - 1.0));
    ++rows;
  }
  EXPECT_LT(lowest_before, 0.8);
  EXPECT_LT(worst_after, 1e-5);
  EXPECT_GT(rows, 500);
}

TEST(SystemStages, EveryFormulationsLayerIntegratesToTheSurfaceArea) {
  // Σ V ζ → |Γ| = π on the ball: the consistent layer to second order in h (≥ 3× per halving); the
  // kernel layers to first order in ε (ε = 3h; ≥ 1.5× per halving: at ε/R = 0.375 and 0.19 the
  // curvature's (ε/R)² terms still show).
  const auto ball = make_ball({0, 0, 0}, 0.5);
  const Domain domain = analytic_domain(*ball);
  struct Case {
    Formulation formulation;
    LayerChoice layer;
    double ratio;
  };
  for (const Case c : {Case{Formulation::vc_local, LayerChoice::consistent, 3.0}, Case{Formulation::vc_local, LayerChoice::kernel, 1.5},
                       Case{Formulation::ddm, LayerChoice::consistent, 1.5}, Case{Formulation::csr_sph, LayerChoice::consistent, 1.5},
                       Case{Formulation::sph, LayerChoice::consistent, 1.5}}) {
    std::vector<double> error;
    for (double h : {1.0 / 16, 1.0 / 32}) {
      ProblemSpec spec = spec_at(h, c.formulation);
      spec.layer = c.layer;
      SystemBuilder b(domain, spec);
      run_stages(b, 5);
      const System& sys = b.system();
      double sum = 0.0;
      for (std::size_t a = 0; a < sys.size(); ++a) {
        if (!sys.fixed[a]) sum += sys.points.volume[a] * sys.layer[a];
        ASSERT_GE(sys.source_weight[a], 0.0);
        ASSERT_LE(sys.source_weight[a], 1.0);
      }
      EXPECT_NEAR(sum, sys.layer_sum, 1e-12 * sum);
      error.push_back(std::abs(sum - ball->boundary_measure()) / ball->boundary_measure());
    }
    const std::string name = to_string(c.formulation) + (c.layer == LayerChoice::kernel ? " kernel layer" : "");
    std::cout << name << ": relative area error " << error[0] << " → " << error[1] << '\n';
    EXPECT_GT(error[0] / error[1], c.ratio) << name << ": " << error[0] << " → " << error[1];
  }
}

TEST(SystemStages, NonlocalAverageWeightsAreAPartitionOfUnityWithinMu) {
  const auto ball = make_ball({0, 0, 0}, 0.5);
  const Domain domain = analytic_domain(*ball);
  const ProblemSpec spec = spec_at(1.0 / 16, Formulation::vc_nonlocal);
  SystemBuilder b(domain, spec);
  run_stages(b, 6);
  const System& sys = b.system();
  const double mu = spec.mu > 0.0 ? spec.mu : spec.horizon;
  ASSERT_EQ(sys.average_begin.size(), sys.size() + 1);
  int rows = 0;
  for (std::size_t a = 0; a < sys.size(); ++a) {
    const auto first = static_cast<std::size_t>(sys.average_begin[a]), last = static_cast<std::size_t>(sys.average_begin[a + 1]);
    if (first == last) {
      ASSERT_EQ(sys.layer[a], 0.0) << "a layer point without an average";
      continue;
    }
    ++rows;
    double total = 0.0;
    for (std::size_t k = first; k < last; ++k) {
      ASSERT_GT(sys.average_weight[k], 0.0);
      const auto j = static_cast<std::size_t>(sys.average_index[k]);
      ASSERT_LE(norm(sys.points.nodes.position(j) - sys.points.nodes.position(a)), mu * (1.0 + 1e-12));
      total += sys.average_weight[k];
    }
    ASSERT_NEAR(total, 1.0, 1e-13) << "row " << a;
  }
  EXPECT_GT(rows, 500);
  // Other formulations average nothing.
  SystemBuilder local(domain, spec_at(1.0 / 16));
  run_stages(local, 6);
  EXPECT_TRUE(local.system().average_index.empty());
}

}  // namespace
}  // namespace nlgeo
