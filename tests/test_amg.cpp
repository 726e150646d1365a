// The BoomerAMG preconditioners (built with PETSc only): the same solution as multigrid-CG within
// the solver tolerance for Robin, pure Neumann and fixed-value data and for implicit time steps,
// on the full nonlocal matrix and on the 7-point surrogate, and iterations that do not grow with
// 1/h at fixed δ/h (the coarse pair h = 1/12, 1/24, so the suite takes seconds).
#include <gtest/gtest.h>

#include <cmath>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/nonlocal/amg_preconditioner.hpp>
#include <nlgeo/nonlocal/problem.hpp>
#include <nlgeo/nonlocal/solver.hpp>
#include <nlgeo/nonlocal/verification.hpp>

#include "tests/preconditioner_cases.hpp"

#if defined(__SANITIZE_ADDRESS__)
// Open MPI (started by PetscInitialize) never frees what MPI_Init allocated, and its stacks are
// complete only with the slow unwinder: third-party leaks, suppressed in this suite alone.
extern "C" const char* __asan_default_options() { return "fast_unwind_on_malloc=0"; }
extern "C" const char* __lsan_default_suppressions() {
  return "leak:libmpi.so\nleak:libopen-pal.so\nleak:libopen-rte.so\nleak:libpmix.so\nleak:libhwloc.so\nleak:libpetsc_real.so\n";
}
#endif

namespace nlgeo {
namespace {

using nlgeo_test::ball;
using nlgeo_test::Data;
using nlgeo_test::max_difference;
using nlgeo_test::solve_with;
using nlgeo_test::spec_for;

constexpr PreconditionerChoice kAmg[] = {PreconditionerChoice::amg, PreconditionerChoice::amg_surrogate};

TEST(Amg, IsBuiltIn) { EXPECT_TRUE(amg_available()); }

TEST(Amg, NamesRoundTrip) {
  for (const PreconditionerChoice choice : kAmg) EXPECT_EQ(parse_preconditioner_choice(to_string(choice)), choice);
  EXPECT_EQ(to_string(PreconditionerChoice::amg_surrogate), "amg-surrogate");
  EXPECT_THROW(parse_preconditioner_choice("boomeramg"), ParameterError);
}

TEST(Amg, IterationsDoNotGrowWithOneOverH) {
  for (const PreconditionerChoice choice : kAmg) {
    std::vector<int> iterations;
    for (double h : {1.0 / 12, 1.0 / 24}) {
      const System sys = build_system(analytic_domain(ball()), spec_for(Data::robin, h));
      iterations.push_back(solve_with(sys, choice).report.iterations);
    }
    EXPECT_LE(iterations[1], 1.5 * iterations[0]) << to_string(choice) << ": " << iterations[0] << " -> " << iterations[1];
    EXPECT_LT(iterations[1], 60) << to_string(choice);
  }
}

TEST(Amg, SameSolutionAsMultigridForEveryKindOfData) {
  for (Data data : {Data::robin, Data::neumann, Data::value}) {
    const System sys = build_system(analytic_domain(ball()), spec_for(data, 1.0 / 16));
    const Solution mg = solve_with(sys, PreconditionerChoice::multigrid);
    for (const PreconditionerChoice choice : kAmg) {
      const Solution amg = solve_with(sys, choice);
      ASSERT_TRUE(amg.report.converged) << to_string(choice);
      EXPECT_EQ(amg.report.method, "pcg-" + to_string(choice));
      EXPECT_GT(amg.report.setup_seconds, 0.0);
      // Both stop at a relative residual of 1e-10: the solutions agree far below the
      // discretisation error (1e-3 here).
      EXPECT_LT(max_difference(mg.u, amg.u), 1e-7) << to_string(choice) << " data " << static_cast<int>(data);
    }
  }
}

TEST(Amg, ImplicitStepsConvergeToTheSameState) {
  const System sys = build_system(analytic_domain(ball()), spec_for(Data::robin, 1.0 / 12));
  TransientOptions o;
  o.scheme = TimeScheme::crank_nicolson;
  o.dt = 0.01;
  o.t_end = 0.05;
  std::vector<double> reference(sys.size(), 0.0);
  o.linear.preconditioner = PreconditionerChoice::multigrid;
  solve_transient(sys, reference, o);
  for (const PreconditionerChoice choice : kAmg) {
    std::vector<double> u(sys.size(), 0.0);
    o.linear.preconditioner = choice;
    const TransientReport rep = solve_transient(sys, u, o);
    EXPECT_LT(max_difference(reference, u), 1e-8) << to_string(choice);
    EXPECT_GT(rep.linear_iterations, 0);
  }
}

TEST(Amg, TheSurrogateIsSevenPointAndTheFullMatrixHasEveryNeighbour) {
  const System sys = build_system(analytic_domain(ball()), spec_for(Data::value, 1.0 / 12));
  const std::vector<double> zero(sys.size(), 0.0);
  const AmgPreconditioner full(sys, 0.0, 1.0, zero, AmgMatrix::full);
  const AmgPreconditioner surrogate(sys, 0.0, 1.0, zero, AmgMatrix::surrogate);
  const auto free_rows = static_cast<std::int64_t>(sys.size() - sys.fixed_count);
  EXPECT_GT(sys.fixed_count, 0U);
  EXPECT_LE(surrogate.matrix_nonzeros(), 7 * free_rows);
  EXPECT_GT(surrogate.matrix_nonzeros(), 5 * free_rows);
  // Free rows keep their free neighbours only: fewer than the operator's pairs plus diagonals.
  EXPECT_LT(full.matrix_nonzeros(), sys.op->neighbour_count() + static_cast<std::int64_t>(sys.size()));
  EXPECT_GT(full.matrix_nonzeros(), 20 * free_rows);
  EXPECT_EQ(full.type(), "hypre");
  std::vector<double> r(sys.size(), 1.0), z;
  full.apply(r, z);
  for (std::size_t a = 0; a < sys.size(); ++a)
    if (sys.fixed[a]) {
      EXPECT_EQ(z[a], 0.0);
    }
}

}  // namespace
}  // namespace nlgeo
