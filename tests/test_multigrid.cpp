// The multigrid preconditioner: iterations independent of h at fixed δ/h (the coarse pair of the
// bench's table), the same solution as Jacobi-CG within the solver tolerance for Robin, pure
// Neumann and fixed-value data and for an implicit time step, and results independent of the
// thread count.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/nonlocal/multigrid.hpp>
#include <nlgeo/nonlocal/problem.hpp>
#include <nlgeo/nonlocal/solver.hpp>
#include <nlgeo/nonlocal/verification.hpp>

#include "tests/preconditioner_cases.hpp"

namespace nlgeo {
namespace {

using nlgeo_test::ball;
using nlgeo_test::Data;
using nlgeo_test::max_difference;
using nlgeo_test::solve_with;
using nlgeo_test::spec_for;

TEST(Multigrid, IterationsDoNotGrowWithOneOverH) {
  for (double ratio : {2.0, 3.0}) {
    std::vector<int> iterations;
    for (double h : {1.0 / 16, 1.0 / 32}) {
      const System sys = build_system(analytic_domain(ball()), spec_for(Data::robin, h, ratio));
      iterations.push_back(solve_with(sys, PreconditionerChoice::multigrid).report.iterations);
    }
    EXPECT_LE(iterations[1], 1.5 * iterations[0]) << "delta/h " << ratio << ": " << iterations[0] << " -> " << iterations[1];
    EXPECT_LT(iterations[1], 40) << "delta/h " << ratio;
  }
}

TEST(Multigrid, SameSolutionAsJacobiForEveryKindOfData) {
  for (Data data : {Data::robin, Data::neumann, Data::value}) {
    const System sys = build_system(analytic_domain(ball()), spec_for(data, 1.0 / 20));
    const Solution jacobi = solve_with(sys, PreconditionerChoice::jacobi);
    const Solution mg = solve_with(sys, PreconditionerChoice::multigrid);
    ASSERT_TRUE(mg.report.converged);
    EXPECT_EQ(mg.report.method, "pcg-multigrid");
    EXPECT_LT(mg.report.iterations, jacobi.report.iterations / 2) << static_cast<int>(data);
    // Both stop at a relative residual of 1e-10: the solutions agree to about that times the
    // condition number's share, far below the discretisation error (1e-3 here).
    EXPECT_LT(max_difference(jacobi.u, mg.u), 1e-7) << static_cast<int>(data);
  }
}

TEST(Multigrid, ImplicitStepsConvergeToTheSameState) {
  const System sys = build_system(analytic_domain(ball()), spec_for(Data::robin, 1.0 / 16));
  std::vector<double> a(sys.size(), 0.0), b(sys.size(), 0.0);
  TransientOptions o;
  o.scheme = TimeScheme::crank_nicolson;
  o.dt = 0.01;
  o.t_end = 0.1;
  o.linear.preconditioner = PreconditionerChoice::jacobi;
  const TransientReport ja = solve_transient(sys, a, o);
  o.linear.preconditioner = PreconditionerChoice::multigrid;
  const TransientReport mg = solve_transient(sys, b, o);
  EXPECT_LT(max_difference(a, b), 1e-8);
  EXPECT_LT(mg.linear_iterations, ja.linear_iterations);
}

TEST(Multigrid, ResultsDoNotDependOnTheThreadCount) {
  const System sys = build_system(analytic_domain(ball()), spec_for(Data::robin, 1.0 / 24));
  std::vector<double> one, two;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = solve_with(sys, PreconditionerChoice::multigrid).u;
  }
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    two = solve_with(sys, PreconditionerChoice::multigrid).u;
  }
  EXPECT_EQ(one, two);
}

TEST(Multigrid, HierarchyShrinksByAboutEightPerLevel) {
  const System sys = build_system(analytic_domain(ball()), spec_for(Data::robin, 1.0 / 32));
  const MultigridPreconditioner mg(sys, 0.0, 1.0, std::vector<double>(sys.size(), 0.0));
  const auto sizes = mg.level_sizes();
  ASSERT_GE(sizes.size(), 2U);
  for (std::size_t l = 1; l < sizes.size(); ++l) {
    EXPECT_LT(sizes[l] * 5, sizes[l - 1]) << "level " << l;
    EXPECT_GT(sizes[l] * 9, sizes[l - 1]) << "level " << l;
  }
  EXPECT_GT(mg.smoother_bound(), 0.5);
  EXPECT_LT(mg.smoother_bound(), 2.5);
}

}  // namespace
}  // namespace nlgeo
