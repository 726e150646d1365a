// nlgeo bench solve: CG iterations against δ and h, and a ~10⁶-point steady Robin solve with its
// wall time per stage and peak memory.
#pragma once

#include <string>

namespace nlgeo::app {

/// Prints the tables; writes them as CSV to `csv` when it is not empty. Returns the exit code.
int bench_solve(double target_points, const std::string& csv);

}  // namespace nlgeo::app
