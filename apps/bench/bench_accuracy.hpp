// nlgeo bench accuracy: run time against error. Every run is a separate `nlgeo solve` process on a
// generated scene (a manufactured solution on the ball, a disc, an interval, a smooth mesh and a
// CAD mesh), swept in h with δ = c h, for each formulation and boundary treatment; its wall time
// and peak memory are measured from outside, its errors and stage times read from report.json.
// With a finite-element peer installed (scripts/setup.sh peer), the same problems are solved by
// gmsh + DOLFINx (P1, P2, CG + BoomerAMG) in the same run.
#pragma once

#include <string>
#include <vector>

namespace nlgeo::app {

struct AccuracyBenchOptions {
  /// Cases to run (ball, disc, interval, torus, bracket); empty: all.
  std::vector<std::string> cases;
  /// Methods to run (see accuracy_methods()); empty: all.
  std::vector<std::string> methods;
  /// The coarse end of each sweep only (two h per case, δ/h = 3): the test's reduced run.
  bool quick = false;
  /// Also run the finite-element peer (refused with the way to install it when it is missing).
  bool peer = false;
  /// Also measure time per point against points (ball, default method), 1 and 2 threads, up to
  /// this many points (0: skip).
  double scaling_points = 0.0;
  /// Output directory for accuracy.csv, accuracy.json, time_to_error.csv and the plots.
  std::string out = "bench-accuracy";
  /// A run that takes longer is stopped and recorded as a timeout.
  double timeout_seconds = 600.0;
  int threads = 0;
  /// The nlgeo executable that runs each case (default: this process's own) and the peer script.
  std::string nlgeo;
  std::string peer_script;
};

/// The method names, in the order the tables list them.
std::vector<std::string> accuracy_methods();
std::vector<std::string> accuracy_cases();

/// Runs the sweeps, prints the time-to-error table, writes the files. Returns the exit code
/// (0 even when single runs fail: they are rows with their message; 1 when nothing ran).
/// @throw ParameterError for an unknown case or method, OutputError for an unwritable directory.
int bench_accuracy(const AccuracyBenchOptions& options);

}  // namespace nlgeo::app
