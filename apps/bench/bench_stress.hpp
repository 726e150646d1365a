// nlgeo bench stress: numerical stability under stress, one row per case. Each case runs the
// library in this process under a time limit (a progress hook that throws at the deadline) and
// states what it expects — converged, stable, refused with a message, blow-up detected — from
// theory measured in the same run (the exact extreme eigenvalues of a small operator, an exact
// conservation identity, the maximum principle); a row passes when what happened is what theory
// says, and no output is NaN.
#pragma once

#include <string>
#include <vector>

namespace nlgeo::app {

struct StressOptions {
  /// Families to run (see stress_families()); empty: all.
  std::vector<std::string> families;
  /// The coarse end of each family (a few cases each, seconds in all): the test's reduced run.
  bool quick = false;
  /// Seconds a case may take before it is stopped and recorded as a timeout.
  double timeout_seconds = 300.0;
  /// Output directory for stress.csv and stress.json.
  std::string out = "bench-stress";
};

/// explicit-dt, long-run, horizon, epsilon, kernels, contrast, geometry, neumann, condition.
std::vector<std::string> stress_families();

/// Runs the cases, prints the table, writes the files. Returns 0 when every row passed, 1
/// otherwise. @throw ParameterError for an unknown family, OutputError for an unwritable directory.
int bench_stress(const StressOptions& options);

}  // namespace nlgeo::app
