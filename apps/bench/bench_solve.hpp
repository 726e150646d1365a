// nlgeo bench solve: CG iterations against δ and h, and a ~10⁶-point steady Robin solve with its
// wall time per stage and peak memory.
#pragma once

#include <string>
#include <vector>

namespace nlgeo::app {

/// Prints the tables; writes them as CSV to `csv` when it is not empty. Returns the exit code.
int bench_solve(double target_points, const std::string& csv);

/// The preconditioner comparison (`nlgeo bench solve --amg`): the steady Robin ball
/// at δ/h = 2, 3, 4 and h = 1 / each of `inverse_spacings` (and 1/64 at δ = 3h), then at about
/// `target_points` points (0: skip), δ = 3h, with multigrid, amg and amg-surrogate: CG iterations,
/// set-up and solve seconds, peak memory of the solve. Needs PETSc for the amg columns.
int bench_solve_amg(double target_points, const std::vector<int>& inverse_spacings, const std::string& csv);

}  // namespace nlgeo::app
