// The discrete problem and its solvers: every formulation and boundary kind against exact
// solutions, the asymptotic-compatibility headline (moment correction), exact mass conservation of
// transient runs, time-scheme orders, thread independence, and every bad input of the solver.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <map>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/problem.hpp>
#include <nlgeo/nonlocal/solver.hpp>
#include <nlgeo/nonlocal/verification.hpp>

namespace nlgeo {
namespace {

// The 3D studies' manufactured solution (nonlocal/verification).
double u_star(const Vec3& x) { return manufactured_u(x); }
Vec3 grad_u_star(const Vec3& x) { return manufactured_gradient(x); }
double minus_laplacian_u_star(const Vec3& x, double) { return -manufactured_laplacian(x); }

BoundaryCondition robin_for_u_star(const AnalyticShape& shape, double alpha) {
  BoundaryCondition bc;
  bc.kind = BoundaryKind::robin;
  bc.alpha = alpha;
  bc.ambient = [&shape, alpha](const Vec3& p, const Vec3&, double) {
    return u_star(p) + dot(grad_u_star(p), shape.query(p).normal) / alpha;
  };
  return bc;
}

BoundaryCondition flux_for_u_star(const AnalyticShape& shape) {
  BoundaryCondition bc;
  bc.kind = BoundaryKind::flux;
  bc.flux = [&shape](const Vec3& p, const Vec3&, double) { return dot(grad_u_star(p), shape.query(p).normal); };
  return bc;
}

ProblemSpec disc_spec(double h) {
  ProblemSpec spec;
  spec.spacing = h;
  spec.horizon = 3.0 * h;
  spec.source = minus_laplacian_u_star;
  return spec;
}

double l2_error(const System& sys, const std::vector<double>& u, bool modulo_constant = false) {
  const double shift = modulo_constant ? mean_difference(sys, u, u_star) : 0.0;
  return error_norms(sys, u, u_star, shift).l2;
}

TEST(Problem, FormulationNamesRoundTrip) {
  for (const std::string name : {"vc-local", "vc-nonlocal", "ddm", "csr-sph", "sph"}) EXPECT_EQ(to_string(parse_formulation(name)), name);
  EXPECT_THROW(parse_formulation("fem"), ParameterError);
  EXPECT_EQ(to_string(parse_time_scheme("crank-nicolson")), "crank-nicolson");
  EXPECT_THROW(parse_time_scheme("rk4"), ParameterError);
}

TEST(Problem, SphMarginalHasUnitMass) {
  // W̄ = ∫_{R^{d−1}} W: ∫_R W̄ = ∫_{R^d} W = 1 in every dimension (the CSR and SPH layers' mass).
  for (int d = 1; d <= 3; ++d) {
    for (const std::string name : {"quintic", "gaussian", "linear"}) {
      const Kernel k = make_kernel(name, d);
      double sum = 0.0;
      const int m = 4000;
      for (int i = 0; i < m; ++i) sum += 2.0 * sph_marginal(k, (i + 0.5) / m) / m;
      EXPECT_NEAR(sum, 1.0, 2e-6) << name << " d=" << d;
    }
  }
}

TEST(Problem, ConsistentLayerSumsToTheSurfaceArea) {
  // Σ V ζ^b = ∫_Γ 1 with cut cells (the disc's perimeter π, the ball's area π): second order.
  const auto disc = make_disc({0, 0, 0}, 0.5);
  double previous = 0.0;
  for (double h : {1.0 / 16, 1.0 / 32, 1.0 / 64}) {
    ProblemSpec spec = disc_spec(h);
    spec.boundary = {robin_for_u_star(*disc, 1.0)};
    const System sys = build_system(analytic_domain(*disc), spec);
    const double error = std::abs(sys.layer_sum - M_PI) / M_PI;
    EXPECT_LT(error, 0.3 * h) << "h = " << h;
    if (previous > 0.0) {
      EXPECT_LT(error, previous);
    }
    previous = error;
  }
}

TEST(Problem, MomentCorrectionFixesTheDiffusionCoefficient) {
  // The headline of asymptotic compatibility: at fixed δ/h = 3 the plain quadrature converges to
  // κ_eff = m (the stencil's discrete second moment), not 1. −Δu = 4 on the disc with u = R² − r²
  // imposed on a collar (a value volume constraint): the computed u is u*/κ_eff, so
  // κ_eff = u*(0)/u(0). Constant kernel, 2D: m = 0.849 at δ = 3h.
  const auto disc = make_disc({0, 0, 0}, 0.5);
  auto exact = [](const Vec3& x) { return 0.25 - x[0] * x[0] - x[1] * x[1]; };
  for (const bool correction : {false, true}) {
    double previous_error = 1.0;
    for (double h : {1.0 / 24, 1.0 / 48}) {
      ProblemSpec spec;
      spec.spacing = h;
      spec.horizon = 3.0 * h;
      spec.kernel = "constant";
      spec.moment_correction = correction;
      spec.source = [](const Vec3&, double) { return 4.0; };
      BoundaryCondition bc;
      bc.kind = BoundaryKind::value;
      bc.value = [exact](const Vec3& x, const Vec3&, double) { return exact(x); };
      spec.boundary = {bc};
      const System sys = build_system(analytic_domain(*disc), spec);
      ASSERT_GT(sys.fixed_count, 0U);
      const Solution sol = solve_steady(sys);
      // the point nearest the centre
      std::size_t centre = 0;
      for (std::size_t a = 0; a < sys.size(); ++a)
        if (norm(sys.points.nodes.position(a)) < norm(sys.points.nodes.position(centre))) centre = a;
      const double kappa_eff = exact(sys.points.nodes.position(centre)) / sol.u[centre];
      if (!correction) {
        // converges to m (at first order in h: the collar's boundary effect), not to 1
        EXPECT_NEAR(kappa_eff, sys.stencil.second_moment, 1.4 * h) << "h = " << h;
        EXPECT_LT(kappa_eff, 0.91);
        EXPECT_NEAR(sys.stencil.second_moment, 0.849, 0.001);
      } else {
        const double error = error_norms(sys, sol.u, exact).l2;
        EXPECT_NEAR(kappa_eff, 1.0, 1e-3) << "h = " << h;
        EXPECT_LT(error, previous_error);
        previous_error = error;
      }
    }
  }
}

TEST(Solver, BallRobinConvergesAtSecondOrder) {
  // Default formulation (vc-local, consistent layer, cut cells, tangential correction, boundary
  // value reconstruction) against u*; measured 1.07e-3 and 4.8e-4 (order 1.96): assert ≥ 1.5 and
  // a level 20x below the plain formulation's 4.5e-2.
  const auto ball = make_ball({0, 0, 0}, 0.5);
  std::vector<double> errors;
  for (double h : {1.0 / 16, 1.0 / 24}) {
    ProblemSpec spec = disc_spec(h);
    spec.boundary = {robin_for_u_star(*ball, 1.0)};
    const System sys = build_system(analytic_domain(*ball), spec);
    const Solution sol = solve_steady(sys);
    EXPECT_TRUE(sol.report.converged);
    EXPECT_LT(sol.report.residual, 1e-10);
    errors.push_back(l2_error(sys, sol.u));
  }
  EXPECT_LT(errors[0], 2.2e-3);
  EXPECT_GT(std::log(errors[0] / errors[1]) / std::log(1.5), 1.5) << errors[0] << " " << errors[1];
}

// The ball's distance, made wrong (|s| × 1.25, the sign kept) deeper than `depth`.
class DistortedBeyond final : public DistanceField {
 public:
  DistortedBeyond(const DistanceField& base, double depth) : base_(base), depth_(depth) {}
  SurfacePoint query(const Vec3& x) const override {
    SurfacePoint q = base_.query(x);
    if (std::abs(q.s) > depth_) q.s *= 1.25;
    return q;
  }

 private:
  const DistanceField& base_;
  double depth_;
};

TEST(Problem, BandReachIsAllTheSystemReads) {
  // band_reach(spec) is what the planner sizes the narrow band by: distances deeper than it must
  // not change the solution at all (bit for bit), and distances from 0.8 of it on must (so the
  // reach is within 25% of what is read, and the test can fail; the deepest lattice neighbour is
  // a little short of δ, so measured: changes of 1e-13 to 1e-7 appear at 0.85). Ball R = 1,
  // h = 1/12, δ = 3h, Robin data.
  const auto ball = make_ball({0, 0, 0}, 1.0);
  const double h = 1.0 / 12;
  auto spec_for = [&](const std::string& formulation, const std::string& variant) {
    ProblemSpec spec = disc_spec(h);
    spec.formulation = parse_formulation(formulation);
    spec.boundary = {robin_for_u_star(*ball, 1.0)};
    if (variant == "no-tangential") spec.tangential_correction = false;
    if (variant == "kernel") spec.layer = LayerChoice::kernel;
    if (variant == "tanh") spec.phase = PhaseField::tanh;
    if (variant == "wide-eps") spec.epsilon = 1.5 * spec.horizon;
    return spec;
  };
  const std::vector<std::pair<std::string, std::string>> cases = {{"vc-local", ""},       {"vc-local", "no-tangential"},
                                                                  {"vc-local", "kernel"}, {"vc-nonlocal", ""},
                                                                  {"ddm", "wide-eps"},    {"csr-sph", "wide-eps"}};
  for (const auto& [formulation, variant] : cases) {
    const ProblemSpec spec = spec_for(formulation, variant);
    const BandReach reach = band_reach(spec);
    const std::vector<double> exact = solve_steady(build_system(analytic_domain(*ball), spec)).u;
    auto solve_distorted = [&](double depth) {
      const DistortedBeyond field(*ball, depth);
      Domain domain = analytic_domain(*ball);
      domain.field = &field;
      return solve_steady(build_system(domain, spec)).u;
    };
    const std::vector<double> beyond = solve_distorted(reach.depth * (1.0 + 1e-9));
    const std::vector<double> within = solve_distorted(0.8 * reach.depth);
    ASSERT_EQ(beyond.size(), exact.size()) << formulation << " " << variant;
    double moved = 0.0;
    for (std::size_t i = 0; i < exact.size(); ++i) {
      ASSERT_EQ(beyond[i], exact[i]) << formulation << " " << variant << " (" << reach.reason << ") at point " << i;
      if (i < within.size()) moved = std::max(moved, std::abs(within[i] - exact[i]));
    }
    EXPECT_TRUE(within.size() != exact.size() || moved > 0.0)
        << formulation << " " << variant << ": reach " << reach.depth << " is not tight";
  }
}

TEST(Solver, ValueCollarFluxClosesTheSteadyBalance) {
  // With fixed values the flux enters through the collar: Σ_{i free, j fixed} V_i a_ij (u_j − u_i)
  // balances the sources exactly at a steady state (the free–free terms cancel by symmetry), so
  // the net is the solver's residual.
  const auto ball = make_ball({0, 0, 0}, 0.5);
  ProblemSpec spec = disc_spec(1.0 / 16);
  spec.source = [](const Vec3&, double) { return 6.0; };  // u = (R² − |x|²) inside, heat made everywhere
  BoundaryCondition value;
  value.kind = BoundaryKind::value;
  value.value = [](const Vec3& x, const Vec3&, double) { return u_star(x); };
  spec.boundary = {value};
  const System sys = build_system(analytic_domain(*ball), spec);
  SolverOptions so;
  so.tolerance = 1e-12;
  const Solution sol = solve_steady(sys, so);
  const Diagnostics dg = diagnose(sys, sol.u, 0.0);
  double collar = 0.0;
  for (double q : dg.collar_flux) collar += q;
  ASSERT_GT(std::abs(dg.source_total), 0.1);
  EXPECT_NEAR(collar, -dg.source_total, 1e-9 * std::abs(dg.source_total));
  EXPECT_NEAR(dg.balance, 0.0, 1e-9 * std::abs(dg.source_total));
  for (double q : dg.region_flux) EXPECT_EQ(q, 0.0) << "no layer carries a flux with fixed values only";
}

TEST(Solver, SpectrumFromCgCoefficientsMatchesTheDenseEigenvalues) {
  // The Lanczos tridiagonal of CG's α, β has the preconditioned operator's extreme eigenvalues as
  // Ritz values: against P^{-1/2} M P^{-1/2}, M = V(−L + D), P = diag(M), from a dense solver.
  const auto ball = make_ball({0, 0, 0}, 0.5);
  ProblemSpec spec = disc_spec(1.0 / 10);
  spec.horizon = 2.0 / 10;                  // δ = 2h: a small dense problem (about 600 points)
  spec.reconstruct_boundary_value = false;  // D = α ζ exactly
  spec.boundary = {robin_for_u_star(*ball, 1.0)};
  // A source that excites every mode: the Krylov space of smooth, odd data misses the even ones
  // (u*'s Robin data and source integrate to 0 on the ball, so the lowest, near-constant mode).
  spec.source = [](const Vec3& x, double) {
    const double v = std::sin(12.9898 * x[0] + 78.233 * x[1] + 37.719 * x[2]) * 43758.5453;
    return v - std::floor(v);
  };
  const System sys = build_system(analytic_domain(*ball), spec);
  SolverOptions so;
  so.tolerance = 1e-13;
  so.estimate_spectrum = true;
  so.preconditioner = PreconditionerChoice::jacobi;  // compared with the dense D⁻¹M below
  const SpectrumEstimate est = solve_steady(sys, so).report.spectrum;
  const auto n = static_cast<Eigen::Index>(sys.size());
  const Eigen::MatrixXd a = Eigen::MatrixXd(sys.op->assemble());
  Eigen::MatrixXd m(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j) {
      const auto k = static_cast<std::size_t>(i);
      m(i, j) = sys.points.volume[k] * (-a(i, j) + (i == j ? sys.layer[k] : 0.0));
    }
  Eigen::VectorXd scale = m.diagonal().cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd pmp = scale.asDiagonal() * (0.5 * (m + m.transpose())) * scale.asDiagonal();
  const Eigen::VectorXd exact = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(pmp, Eigen::EigenvaluesOnly).eigenvalues();
  ASSERT_LT((m - m.transpose()).norm(), 1e-12 * m.norm()) << "V(−L + D) should be symmetric";
  EXPECT_GT(est.ritz_values, 10);
  EXPECT_NEAR(est.lambda_max, exact[n - 1], 1e-8 * exact[n - 1]);
  EXPECT_NEAR(est.lambda_min, exact[0], 1e-6 * exact[0]);
  EXPECT_NEAR(est.condition, exact[n - 1] / exact[0], 1e-6 * exact[n - 1] / exact[0]);
}

TEST(Solver, StiffRobinStaysDefiniteAndConverges) {
  // A large heat-transfer coefficient α: cut-cell points outside Γ extrapolate u(p) outwards by
  // their depth, and with α |depth| / κ > 1 that flipped the sign of their Robin term (CG broke
  // down from α ≈ 30 at h = 1/25). Limited to α |depth| / κ ≤ ½, the solve converges; the
  // limited rows lose the reconstruction's order where α h ≫ κ (measured: orders 1.34 at α = 100
  // and 0.5 at 10⁴ from h = 1/16 to 1/24, errors 3.3e-4 and 6.2e-4 against 7.6e-4 at α = 1).
  const auto ball = make_ball({0, 0, 0}, 0.5);
  for (double alpha : {100.0, 1e4}) {
    std::vector<double> error;
    for (double h : {1.0 / 16, 1.0 / 24}) {
      ProblemSpec spec = disc_spec(h);
      BoundaryCondition bc = robin_for_u_star(*ball, alpha);
      spec.boundary = {bc};
      const System sys = build_system(analytic_domain(*ball), spec);
      const Solution sol = solve_steady(sys);
      ASSERT_TRUE(sol.report.converged) << "alpha " << alpha;
      error.push_back(l2_error(sys, sol.u));
    }
    const double order = std::log(error[0] / error[1]) / std::log(1.5);
    if (alpha <= 100.0) {
      EXPECT_GT(order, 1.2) << "alpha " << alpha << ": " << error[0] << " → " << error[1];
    }
    EXPECT_GT(order, 0.3) << "alpha " << alpha << ": " << error[0] << " → " << error[1];
    EXPECT_LT(error[1], 1e-3) << "alpha " << alpha;
  }
}

TEST(Solver, EveryFormulationSolvesTheDiscRobinProblem) {
  // 2D disc, Robin α = 1, u*: each formulation converges (error falls from h = 1/16 to 1/32) and
  // vc-local's consistent layer is the most accurate.
  const auto disc = make_disc({0, 0, 0}, 0.5);
  std::map<std::string, std::vector<double>> errors;
  for (const std::string name : {"vc-local", "vc-nonlocal", "ddm", "csr-sph", "sph"}) {
    for (double h : {1.0 / 16, 1.0 / 32}) {
      ProblemSpec spec = disc_spec(h);
      spec.formulation = parse_formulation(name);
      spec.boundary = {robin_for_u_star(*disc, 1.0)};
      const System sys = build_system(analytic_domain(*disc), spec);
      const Solution sol = solve_steady(sys);
      EXPECT_TRUE(sol.report.converged) << name;
      if (name == "vc-nonlocal") {
        EXPECT_GT(sol.report.outer_iterations, 1) << "Robin data averaged by K_mu need a Picard iteration";
      }
      errors[name].push_back(l2_error(sys, sol.u));
    }
    EXPECT_LT(errors[name][1], errors[name][0]) << name;
  }
  for (const auto& [name, e] : errors) {
    if (name != "vc-local") {
      EXPECT_LT(errors["vc-local"][1], e[1]) << name;
    }
  }
}

TEST(Solver, PureNeumannReportsTheSolvabilityConstant) {
  // Pure Neumann data of u*: compatible in the continuum, so c is small and falls with h; the
  // solution is fixed by its mean (and, asked for, by its mass).
  // off-centre, so the data are not compatible by symmetry alone
  const auto ball = make_ball({0.1, 0.2, 0.05}, 0.5);
  double previous_c = 1.0;
  for (double h : {1.0 / 16, 1.0 / 24}) {
    ProblemSpec spec = disc_spec(h);
    spec.boundary = {flux_for_u_star(*ball)};
    const System sys = build_system(analytic_domain(*ball), spec);
    EXPECT_TRUE(sys.pure_neumann);
    const Solution sol = solve_steady(sys);
    EXPECT_LT(std::abs(sol.report.neumann_c), previous_c);
    previous_c = std::abs(sol.report.neumann_c);
    EXPECT_LT(l2_error(sys, sol.u, true), 3e-3);
    const Diagnostics dg = diagnose(sys, sol.u, 0.0, sol.report.neumann_c);
    EXPECT_NEAR(dg.mass, 0.0, 1e-12);                 // mean 0
    EXPECT_GT(std::abs(sol.report.neumann_c), 1e-8);  // a real correction, not round-off
    EXPECT_NEAR(dg.balance, 0.0, 1e-12);              // sources + fluxes − c Σ ζ^b = 0 (each term is O(1))
    SolverOptions mass;
    mass.nullspace = NullspaceChoice::mass;
    mass.nullspace_value = 2.5;
    EXPECT_NEAR(diagnose(sys, solve_steady(sys, mass).u, 0.0).mass, 2.5, 1e-12);
  }
}

TEST(Solver, FluxPerRegionBalancesTheSource) {
  // Steady Robin: the boundary flux (negative: leaving) balances the source to the solver tolerance.
  const auto ball = make_ball({0.1, 0.2, 0.05}, 0.5);
  ProblemSpec spec = disc_spec(1.0 / 16);
  spec.boundary = {robin_for_u_star(*ball, 1.0)};
  const System sys = build_system(analytic_domain(*ball), spec);
  const Solution sol = solve_steady(sys);
  const Diagnostics dg = diagnose(sys, sol.u, 0.0);
  ASSERT_EQ(dg.region_flux.size(), 1U);
  EXPECT_GT(std::abs(dg.region_flux[0]), 0.1);
  EXPECT_NEAR(dg.region_flux[0] + dg.source_total, 0.0, 1e-8 * std::abs(dg.region_flux[0]));
  // and the flux approximates ∫_Γ ∂u*/∂n = ∫_Ω Δu* (= −source_total exactly in the continuum)
  EXPECT_NEAR(dg.layer_sum, M_PI, 0.02);
}

TEST(Solver, ValueConditionOnOneRegionFluxOnTheOther) {
  // A ball whose cap x > 0.25 is a value region (u = u* on a collar outside it) and whose rest
  // carries the flux of u*; the region comes from a wrapped field, as a mesh group would.
  struct TwoRegionBall : DistanceField {
    std::unique_ptr<AnalyticShape> ball = make_ball({0, 0, 0}, 0.5);
    SurfacePoint query(const Vec3& x) const override {
      SurfacePoint q = ball->query(x);
      q.region = q.closest[0] > 0.25 ? 1 : 0;
      return q;
    }
  } field;
  Domain dom;
  dom.field = &field;
  dom.dimension = 3;
  dom.bounds = field.ball->bounds();
  std::vector<double> errors;
  for (double h : {1.0 / 16, 1.0 / 24}) {
    ProblemSpec spec = disc_spec(h);
    BoundaryCondition value;
    value.kind = BoundaryKind::value;
    value.value = [](const Vec3& x, const Vec3&, double) { return u_star(x); };
    spec.boundary = {flux_for_u_star(*field.ball), value};
    const System sys = build_system(dom, spec);
    EXPECT_GT(sys.fixed_count, 0U);
    EXPECT_FALSE(sys.pure_neumann);
    const Solution sol = solve_steady(sys);
    errors.push_back(l2_error(sys, sol.u));
    const Diagnostics dg = diagnose(sys, sol.u, 0.0);
    ASSERT_EQ(dg.region_flux.size(), 2U);
    EXPECT_EQ(dg.region_flux[1], 0.0);  // the value region carries no layer flux
    EXPECT_GT(std::abs(dg.region_flux[0]), 0.01);
  }
  EXPECT_LT(errors[1], errors[0]);
  EXPECT_LT(errors[1], 8e-3) << errors[0] << " " << errors[1];
}

TEST(Solver, NonlinearBoundaryConditionByNewton) {
  // g(u) = ∂u*/∂n − γ (u³ − u*³) at p: u* solves it; Newton converges in a few iterations.
  const auto disc = make_disc({0, 0, 0}, 0.5);
  BoundaryCondition bc;
  bc.kind = BoundaryKind::nonlinear;
  const double gamma = 2.0;
  const AnalyticShape* shape = disc.get();
  bc.nonlinear = [shape, gamma](const Vec3& p, const Vec3&, double u) {
    const double us = u_star(p);
    return dot(grad_u_star(p), shape->query(p).normal) - gamma * (u * u * u - us * us * us);
  };
  bc.nonlinear_derivative = [gamma](const Vec3&, const Vec3&, double u) { return -3.0 * gamma * u * u; };
  std::vector<double> errors;
  for (double h : {1.0 / 16, 1.0 / 32}) {
    ProblemSpec spec = disc_spec(h);
    spec.boundary = {bc};
    const System sys = build_system(analytic_domain(*disc), spec);
    const Solution sol = solve_steady(sys);
    EXPECT_GT(sol.report.outer_iterations, 2);
    EXPECT_LT(sol.report.outer_iterations, 15);
    errors.push_back(l2_error(sys, sol.u));
  }
  EXPECT_LT(errors[1], 0.5 * errors[0]);
}

TEST(Transient, ExplicitPureNeumannConservesMassOver10000Steps) {
  // Compatible data (zero flux, no source): the mass drifts only by round-off.
  const auto disc = make_disc({0, 0, 0}, 0.5);
  ProblemSpec spec;
  spec.spacing = 1.0 / 16;
  spec.horizon = 3.0 / 16;
  BoundaryCondition bc;
  bc.kind = BoundaryKind::flux;
  bc.flux = [](const Vec3&, const Vec3&, double) { return 0.0; };
  spec.boundary = {bc};
  const System sys = build_system(analytic_domain(*disc), spec);
  std::vector<double> u(sys.size());
  for (std::size_t a = 0; a < u.size(); ++a) u[a] = u_star(sys.points.nodes.position(a));
  TransientOptions to;
  to.t_end = 10000 * 0.9 * explicit_dt_limit(sys);
  const TransientReport rep = solve_transient(sys, u, to);
  EXPECT_EQ(rep.steps, 10000);
  double scale = 0.0;  // Σ V |u0|: the mass of u* itself is ≈ 0 by symmetry
  for (std::size_t a = 0; a < u.size(); ++a) scale += sys.points.volume[a] * std::abs(u_star(sys.points.nodes.position(a)));
  EXPECT_LE(std::abs(rep.mass_final - rep.mass_initial), 1e-12 * scale);
}

TEST(Transient, WithoutTheCorrectionTheDriftIsTheSourceIntegral) {
  // Incompatible data with c off: the mass changes by exactly t · Σ V (ζ^b g + f).
  const auto disc = make_disc({0, 0, 0}, 0.5);
  ProblemSpec spec;
  spec.spacing = 1.0 / 16;
  spec.horizon = 3.0 / 16;
  spec.neumann_correction = false;
  spec.source = [](const Vec3& x, double) { return 1.0 + x[0]; };
  BoundaryCondition bc;
  bc.kind = BoundaryKind::flux;
  bc.flux = [](const Vec3& p, const Vec3&, double) { return 0.3 + p[1]; };
  spec.boundary = {bc};
  const System sys = build_system(analytic_domain(*disc), spec);
  std::vector<double> u(sys.size(), 0.0);
  const Diagnostics dg = diagnose(sys, u, 0.0);
  const double rate = dg.source_total + dg.region_flux[0];
  TransientOptions to;
  to.t_end = 2000 * explicit_dt_limit(sys) * 0.9;
  const TransientReport rep = solve_transient(sys, u, to);
  EXPECT_NEAR(rep.mass_final - rep.mass_initial, rate * to.t_end, 1e-11 * std::abs(rate * to.t_end));
  // the steady problem is singular: refused with the numbers and the fix
  try {
    (void)solve_steady(sys);
    FAIL() << "expected a singular-system error";
  } catch (const ParameterError& e) {
    EXPECT_NE(std::string(e.what()).find("correction"), std::string::npos) << e.what();
  }
}

TEST(Transient, ImplicitSchemesReachTheSteadyStateAndHaveTheirOrders) {
  // Robin disc with data modulated in time, (1 + ½ sin 2t) × (steady data), from the t = 0 steady
  // state (so no stiff transient): implicit Euler is first order in dt, Crank–Nicolson second;
  // with constant data both reach the steady solution.
  const auto disc = make_disc({0, 0, 0}, 0.5);
  ProblemSpec spec = disc_spec(1.0 / 16);
  const BoundaryCondition steady_bc = robin_for_u_star(*disc, 1.0);
  BoundaryCondition bc = steady_bc;
  bc.ambient = [steady_bc](const Vec3& p, const Vec3& n, double t) {
    return (1.0 + 0.5 * std::sin(2.0 * t)) * steady_bc.ambient(p, n, 0.0);
  };
  spec.boundary = {bc};
  spec.source = [](const Vec3& x, double t) { return (1.0 + 0.5 * std::sin(2.0 * t)) * minus_laplacian_u_star(x, 0.0); };
  const System sys = build_system(analytic_domain(*disc), spec);
  const Solution start = solve_steady(sys, {}, 0.0);
  auto run = [&](TimeScheme scheme, double dt, double t_end) {
    std::vector<double> u = start.u;
    TransientOptions to;
    to.scheme = scheme;
    to.dt = dt;
    to.t_end = t_end;
    (void)solve_transient(sys, u, to);
    return u;
  };
  auto distance = [&](const std::vector<double>& a, const std::vector<double>& b) {
    double m = 0.0;
    for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
    return m;
  };
  const std::vector<double> reference = run(TimeScheme::crank_nicolson, 0.0005, 0.4);
  const double ie1 = distance(run(TimeScheme::implicit_euler, 0.02, 0.4), reference);
  const double ie2 = distance(run(TimeScheme::implicit_euler, 0.01, 0.4), reference);
  const double cn1 = distance(run(TimeScheme::crank_nicolson, 0.02, 0.4), reference);
  const double cn2 = distance(run(TimeScheme::crank_nicolson, 0.01, 0.4), reference);
  EXPECT_NEAR(std::log2(ie1 / ie2), 1.0, 0.2) << ie1 << " " << ie2;
  EXPECT_NEAR(std::log2(cn1 / cn2), 2.0, 0.3) << cn1 << " " << cn2;
  EXPECT_LT(cn2, ie2);

  ProblemSpec constant = disc_spec(1.0 / 16);
  constant.boundary = {steady_bc};
  const System still = build_system(analytic_domain(*disc), constant);
  const Solution steady = solve_steady(still);
  std::vector<double> u(still.size(), 0.0);
  TransientOptions to;
  to.scheme = TimeScheme::implicit_euler;
  to.dt = 0.05;
  to.t_end = 20.0;
  (void)solve_transient(still, u, to);
  EXPECT_LT(distance(u, steady.u), 1e-8);
}

TEST(Transient, UnstableExplicitStepIsRefusedAndBlowUpDetected) {
  const auto disc = make_disc({0, 0, 0}, 0.5);
  ProblemSpec spec = disc_spec(1.0 / 16);
  spec.boundary = {robin_for_u_star(*disc, 1.0)};
  const System sys = build_system(analytic_domain(*disc), spec);
  const double limit = explicit_dt_limit(sys);
  std::vector<double> u(sys.size(), 1.0);
  TransientOptions to;
  to.dt = 1.5 * limit;
  to.t_end = 1000 * to.dt;
  try {
    (void)solve_transient(sys, u, to);
    FAIL() << "expected the step to be refused";
  } catch (const ParameterError& e) {
    EXPECT_NE(std::string(e.what()).find("stability limit"), std::string::npos) << e.what();
  }
  // forced: with dt above 2 / λ_max (λ_max by power iteration) the run must blow up and say so
  std::vector<double> v(sys.size()), lv;
  for (std::size_t a = 0; a < v.size(); ++a) v[a] = (a % 7) - 3.0;
  double lambda = 0.0;
  for (int it = 0; it < 200; ++it) {
    sys.op->apply(v, lv);
    double nv = 0.0;
    for (double x : lv) nv += x * x;
    nv = std::sqrt(nv);
    double n0 = 0.0;
    for (double x : v) n0 += x * x;
    lambda = nv / std::sqrt(n0);
    for (std::size_t a = 0; a < v.size(); ++a) v[a] = lv[a] / nv;
  }
  EXPECT_LE(lambda, 2.0 / limit);  // Gershgorin bounds the spectrum
  to.dt = 1.2 * 2.0 / lambda;
  to.t_end = 3000 * to.dt;
  for (std::size_t a = 0; a < u.size(); ++a) u[a] = 1.0 + 1e-3 * v[a];
  to.force = true;
  try {
    (void)solve_transient(sys, u, to);
    FAIL() << "expected blow-up";
  } catch (const ConvergenceError& e) {
    EXPECT_NE(std::string(e.what()).find("blew up at step"), std::string::npos) << e.what();
  }
  // the limit is a real bound: just below it the run stays bounded
  std::vector<double> w(sys.size(), 1.0);
  to.force = false;
  to.dt = 0.99 * limit;
  to.t_end = 2000 * to.dt;
  EXPECT_NO_THROW((void)solve_transient(sys, w, to));
}

TEST(Transient, GivenLimitsAreTheOnesEnforcedAndMatchTheEstimate) {
  // The caller's explicit_dt_limits at (u0, t_start) are what solve_transient reports and
  // enforces (it does not estimate them again): a dt between the given limit and the true one is
  // refused, and the estimate at u0 equals what the solver reports without them.
  const auto disc = make_disc({0, 0, 0}, 0.5);
  ProblemSpec spec = disc_spec(1.0 / 16);
  spec.boundary = {robin_for_u_star(*disc, 1.0)};
  const System sys = build_system(analytic_domain(*disc), spec);
  std::vector<double> u(sys.size(), 1.0);
  const ExplicitDtLimits limits = explicit_dt_limits(sys, u, 0.0);
  EXPECT_GT(limits.estimate, limits.gershgorin);
  TransientOptions to;
  to.t_end = 5 * limits.estimate;
  std::vector<double> w = u;
  const TransientReport own = solve_transient(sys, w, to);
  EXPECT_EQ(own.dt_limit, limits.estimate);
  EXPECT_EQ(own.dt_limit_gershgorin, limits.gershgorin);
  to.limits = ExplicitDtLimits{0.5 * limits.estimate, 0.5 * limits.gershgorin};
  to.dt = 0.75 * limits.estimate;  // stable, but above the limit given
  w = u;
  EXPECT_THROW((void)solve_transient(sys, w, to), ParameterError);
  to.dt = 0.0;  // auto: 0.9 of the given limit
  w = u;
  const TransientReport given = solve_transient(sys, w, to);
  EXPECT_EQ(given.dt_limit, 0.5 * limits.estimate);
  EXPECT_LE(given.dt, 0.9 * 0.5 * limits.estimate * (1.0 + 1e-12));
}

TEST(Solver, ResultsDoNotDependOnTheThreadCount) {
  const auto ball = make_ball({0, 0, 0}, 0.5);
  ProblemSpec spec = disc_spec(1.0 / 16);
  spec.boundary = {robin_for_u_star(*ball, 1.0)};
  std::vector<std::vector<double>> results;
  for (int threads : {1, 2}) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
    const System sys = build_system(analytic_domain(*ball), spec);
    results.push_back(solve_steady(sys).u);
  }
  ASSERT_EQ(results[0].size(), results[1].size());
  for (std::size_t i = 0; i < results[0].size(); ++i) ASSERT_EQ(results[0][i], results[1][i]) << i;
}

TEST(BadInput, EachCaseNamesTheProblemAndTheFix) {
  const auto disc = make_disc({0, 0, 0}, 0.5);
  auto expect_error = [&](ProblemSpec spec, const std::string& needle) {
    if (spec.boundary.empty()) spec.boundary = {robin_for_u_star(*disc, 1.0)};
    try {
      const System sys = build_system(analytic_domain(*disc), spec);
      (void)solve_steady(sys);
      ADD_FAILURE() << "expected an error mentioning '" << needle << "'";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  ProblemSpec s = disc_spec(1.0 / 16);
  s.horizon = 0.5 / 16;
  expect_error(s, "is not larger than the grid spacing");  // δ < h
  s.horizon = 1.0 / 16;
  expect_error(s, "is not larger than the grid spacing");  // δ = h: every kernel vanishes at r = δ, no neighbour
  s = disc_spec(1.0 / 16);
  s.horizon = 0.6;
  expect_error(s, "inradius");  // δ larger than the part
  s = disc_spec(1.0 / 64);
  s.layer = LayerChoice::kernel;
  s.epsilon = 0.7;
  expect_error(s, "layer width");  // ε larger than the part
  s = disc_spec(2.0);
  s.horizon = 6.0;
  expect_error(s, "larger than the part");  // h larger than the part
  s = disc_spec(1.0 / 16);
  s.kappa = [](const Vec3& x) { return x[0]; };
  expect_error(s, "kappa must be positive");
  s = disc_spec(1.0 / 16);
  BoundaryCondition bad;
  bad.kind = BoundaryKind::robin;
  bad.alpha = -1.0;
  bad.ambient = [](const Vec3&, const Vec3&, double) { return 0.0; };
  s.boundary = {bad};
  expect_error(s, "alpha must be positive");
  // non-convergence is an error, never a silent return
  s = disc_spec(1.0 / 16);
  s.boundary = {robin_for_u_star(*disc, 1.0)};
  const System sys = build_system(analytic_domain(*disc), s);
  SolverOptions few;
  few.max_iterations = 3;
  EXPECT_THROW((void)solve_steady(sys, few), ConvergenceError);
}

}  // namespace
}  // namespace nlgeo

namespace nlgeo {
namespace {

/// A linear solver of its own (Jacobi-preconditioned CG written out on M = V (σ + τ (−L + D))),
/// counting its calls: what the MPI runs' KSP does, without MPI.
class CountingSolver final : public LinearSolver {
 public:
  LinearSolveResult solve(const System& sys, const LinearSystem& m, const std::vector<double>& b, std::vector<double>& x,
                          const SolverOptions& options) override {
    ++calls;
    last = m;
    // M x = V b by Jacobi-preconditioned CG on the same symmetric form, written out here.
    const std::size_t n = sys.size();
    std::vector<double> lx, r(n), z(n), p(n), q(n);
    const std::vector<double>& v = sys.points.volume;
    auto apply = [&](const std::vector<double>& in, std::vector<double>& out) {
      std::vector<double> masked = in;
      for (std::size_t a = 0; a < n; ++a)
        if (sys.fixed[a]) masked[a] = 0.0;
      sys.op->apply(masked, lx);
      for (std::size_t a = 0; a < n; ++a)
        out[a] = sys.fixed[a] ? 0.0 : v[a] * (m.sigma * masked[a] + m.tau * (-lx[a] + (*m.diag)[a] * masked[a]));
    };
    std::vector<double> inv(n, 0.0);
    for (std::size_t a = 0; a < n; ++a)
      if (!sys.fixed[a]) inv[a] = 1.0 / (v[a] * (m.sigma + m.tau * (-sys.op->diagonal()[a] + (*m.diag)[a])));
    apply(x, q);
    double bb = 0.0;
    for (std::size_t a = 0; a < n; ++a) {
      r[a] = sys.fixed[a] ? 0.0 : v[a] * b[a] - q[a];
      bb += sys.fixed[a] ? 0.0 : v[a] * b[a] * v[a] * b[a];
      z[a] = inv[a] * r[a];
    }
    p = z;
    double rz = 0.0, rr = 0.0;
    for (std::size_t a = 0; a < n; ++a) rz += r[a] * z[a], rr += r[a] * r[a];
    LinearSolveResult out;
    while (std::sqrt(rr) > options.tolerance * std::sqrt(bb) && out.iterations < 5000) {
      apply(p, q);
      double pq = 0.0;
      for (std::size_t a = 0; a < n; ++a) pq += p[a] * q[a];
      const double alpha = rz / pq;
      double next = 0.0;
      rr = 0.0;
      for (std::size_t a = 0; a < n; ++a) {
        x[a] += alpha * p[a];
        r[a] -= alpha * q[a];
        z[a] = inv[a] * r[a];
        next += r[a] * z[a];
        rr += r[a] * r[a];
      }
      for (std::size_t a = 0; a < n; ++a) p[a] = z[a] + next / rz * p[a];
      rz = next;
      ++out.iterations;
    }
    for (std::size_t a = 0; a < n; ++a)
      if (sys.fixed[a]) x[a] = 0.0;
    out.residual = std::sqrt(rr / bb);
    out.converged = out.residual <= options.tolerance;
    return out;
  }
  std::string method() const override { return "counting-cg"; }
  int calls = 0;
  LinearSystem last;
};

TEST(Solver, AnExternalLinearSolverCarriesOutEverySolve) {
  // SolverOptions::linear_solver (the MPI runs' seam): solve_steady and the implicit schemes hand
  // it each linear solve with the matrix's σ, τ and D, and report its iterations and its name.
  const auto ball = make_ball({0, 0, 0}, 0.5);
  ProblemSpec spec = disc_spec(1.0 / 12);
  BoundaryCondition robin;
  robin.kind = BoundaryKind::robin;
  robin.alpha = 2.0;
  robin.ambient = [](const Vec3& p, const Vec3&, double) { return u_star(p); };
  spec.boundary = {robin};
  const System sys = build_system(analytic_domain(*ball), spec);
  const Solution reference = solve_steady(sys);
  auto counting = std::make_shared<CountingSolver>();
  SolverOptions so;
  so.linear_solver = counting;
  const Solution sol = solve_steady(sys, so);
  EXPECT_EQ(counting->calls, 1);
  EXPECT_EQ(counting->last.sigma, 0.0);
  EXPECT_EQ(counting->last.tau, 1.0);
  EXPECT_FALSE(counting->last.project);
  EXPECT_EQ(sol.report.method, "counting-cg");
  EXPECT_GT(sol.report.iterations, 0);
  double worst = 0.0, scale = 0.0;
  for (std::size_t a = 0; a < sys.size(); ++a) {
    worst = std::max(worst, std::abs(sol.u[a] - reference.u[a]));
    scale = std::max(scale, std::abs(reference.u[a]));
  }
  EXPECT_LT(worst, 1e-7 * scale);  // both stop at ‖r‖ ≤ 1e-10 ‖V b‖

  TransientOptions to;
  to.scheme = TimeScheme::implicit_euler;
  to.dt = 0.01;
  to.t_end = 0.05;
  to.linear.linear_solver = counting;
  std::vector<double> u(sys.size(), 0.0);
  counting->calls = 0;
  solve_transient(sys, u, to);
  EXPECT_EQ(counting->calls, 5);  // one per step
  EXPECT_DOUBLE_EQ(counting->last.sigma, 1.0 / 0.01);
}

}  // namespace
}  // namespace nlgeo
