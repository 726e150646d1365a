// nlgeo bench solve: CG iterations against δ and h (at fixed δ they should not grow with 1/h: the
// nonlocal operator's spectrum is bounded by ~1/δ²), and a steady Robin solve on a 3D ball of
// about --points points with δ = 3h: wall time per stage and peak memory.
#include "apps/bench/bench_solve.hpp"

#include <malloc.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/atomic_file.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/mesh_io.hpp>
#include <nlgeo/nonlocal/amg_preconditioner.hpp>
#include <nlgeo/nonlocal/problem.hpp>
#include <nlgeo/nonlocal/solver.hpp>
#include <nlgeo/nonlocal/verification.hpp>

#include "apps/common/resource_paths.hpp"

namespace nlgeo::app {
namespace {

using Clock = std::chrono::steady_clock;

struct Run {
  std::size_t points = 0;
  int iterations = 0;
  double build = 0.0, solve = 0.0, l2 = 0.0;
  std::vector<std::pair<std::string, double>> stages;
  int tangential_passes = 0;
};

Run robin_ball(double h, double delta, PreconditionerChoice preconditioner = SolverOptions{}.preconditioner) {
  const auto ball = make_ball({0, 0, 0}, 0.5);
  const Domain dom = analytic_domain(*ball);
  const AnalyticShape* shape = ball.get();
  ProblemSpec spec;
  spec.spacing = h;
  spec.horizon = delta;
  spec.source = [](const Vec3& x, double) { return -manufactured_laplacian(x); };
  BoundaryCondition bc;
  bc.kind = BoundaryKind::robin;
  bc.alpha = 1.0;
  bc.ambient = [shape](const Vec3& p, const Vec3&, double) {
    return manufactured_u(p) + dot(manufactured_gradient(p), shape->query(p).normal);
  };
  spec.boundary = {bc};
  Run run;
  const auto t0 = Clock::now();
  const System sys = build_system(dom, spec);
  const auto t1 = Clock::now();
  SolverOptions options;
  options.preconditioner = preconditioner;
  const Solution sol = solve_steady(sys, options);
  const auto t2 = Clock::now();
  run.points = sys.size();
  run.iterations = sol.report.iterations;
  run.build = std::chrono::duration<double>(t1 - t0).count();
  run.solve = std::chrono::duration<double>(t2 - t1).count();
  run.l2 = error_norms(sys, sol.u, manufactured_u).l2;
  run.stages = sys.stage_seconds;
  run.tangential_passes = sys.tangential_passes;
  return run;
}

/// The default scene's problem on its mesh (data/meshes/spot.obj, exact distances): f = 10,
/// Robin α = 1 towards u∞ = 0, δ = 3h. Its CG iterations.
double spot_iterations(double h, PreconditionerChoice preconditioner) {
  const TriangleMesh mesh = load_mesh(data_dir() / "meshes" / "spot.obj");
  const ExactDistance exact(mesh);
  Domain dom;
  dom.field = &exact;
  dom.bounds = bounding_box(mesh);
  ProblemSpec spec;
  spec.spacing = h;
  spec.horizon = 3.0 * h;
  spec.source = [](const Vec3&, double) { return 10.0; };
  BoundaryCondition bc;
  bc.kind = BoundaryKind::robin;
  bc.alpha = 1.0;
  bc.ambient = [](const Vec3&, const Vec3&, double) { return 0.0; };
  spec.boundary = {bc};
  SolverOptions options;
  options.preconditioner = preconditioner;
  return solve_steady(build_system(dom, spec), options).report.iterations;
}

/// CG iterations (per solve; per step for the time schemes, 5 steps of dt = 0.01) of the
/// manufactured problem on the ball with pure Neumann or fixed-value data, of Robin time steps,
/// of a Robin plate 1 × 1 × 0.15 (aspect ratio 1:6.7), and of the default scene's mesh, δ = 3h.
double iterations_for(const std::string& problem, double h, PreconditionerChoice preconditioner) {
  if (problem == "spot") return spot_iterations(h, preconditioner);
  const auto shape = problem == "plate" ? make_box({-0.5, -0.5, -0.075}, {0.5, 0.5, 0.075}) : make_ball({0, 0, 0}, 0.5);
  ProblemSpec spec = manufactured_robin_spec(h);
  BoundaryCondition bc;
  if (problem == "neumann") {
    bc.kind = BoundaryKind::flux;
    bc.flux = [](const Vec3& p, const Vec3& n, double) { return dot(manufactured_gradient(p), n); };
    spec.boundary = {bc};
  } else if (problem == "value") {
    bc.kind = BoundaryKind::value;
    bc.value = [](const Vec3& x, const Vec3&, double) { return manufactured_u(x); };
    spec.boundary = {bc};
  }
  const System sys = build_system(analytic_domain(*shape), spec);
  if (problem == "implicit" || problem == "crank-nicolson") {
    TransientOptions o;
    o.scheme = problem == "implicit" ? TimeScheme::implicit_euler : TimeScheme::crank_nicolson;
    o.dt = 0.01;
    o.t_end = 0.05;
    o.linear.preconditioner = preconditioner;
    std::vector<double> u(sys.size(), 0.0);
    return static_cast<double>(solve_transient(sys, u, o).linear_iterations) / 5.0;
  }
  SolverOptions options;
  options.preconditioner = preconditioner;
  return solve_steady(sys, options).report.iterations;
}

double peak_rss_gib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / (1024.0 * 1024.0);  // ru_maxrss is in KiB on Linux
}

/// Resident memory now and its peak since the last reset, GiB (/proc/self/status).
struct Resident {
  double now = 0.0, peak = 0.0;
};
Resident resident() {
  std::ifstream status("/proc/self/status");
  Resident r;
  std::string key;
  double kib = 0.0;
  while (status >> key) {
    if (key == "VmRSS:" && status >> kib) r.now = kib / (1024.0 * 1024.0);
    if (key == "VmHWM:" && status >> kib) r.peak = kib / (1024.0 * 1024.0);
  }
  return r;
}
/// The peak starts again from the resident memory now (freed heap handed back first).
void reset_peak() {
  malloc_trim(0);
  std::ofstream("/proc/self/clear_refs") << "5";
}

/// One steady Robin solve on the ball with one preconditioner, its memory measured.
struct AmgRun {
  std::size_t points = 0;
  double neighbours = 0.0;  // off-diagonal entries per row of the operator
  int iterations = 0;
  double setup = 0.0, solve = 0.0, l2 = 0.0;
  double before = 0.0, peak = 0.0;  // resident GiB before the solve and at its peak
};
AmgRun amg_run(const System& sys, PreconditionerChoice choice) {
  AmgRun run;
  run.points = sys.size();
  run.neighbours = static_cast<double>(sys.op->neighbour_count()) / static_cast<double>(sys.size());
  reset_peak();
  run.before = resident().now;
  SolverOptions options;
  options.preconditioner = choice;
  const auto t0 = Clock::now();
  const Solution sol = solve_steady(sys, options);
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  run.peak = resident().peak;
  run.iterations = sol.report.iterations;
  run.setup = sol.report.setup_seconds;
  run.solve = seconds - run.setup;
  run.l2 = error_norms(sys, sol.u, manufactured_u).l2;
  return run;
}

/// The solve's own memory (preconditioner, CG vectors) in bytes per point.
double extra_bytes_per_point(const AmgRun& r) { return (r.peak - r.before) * 1024.0 * 1024.0 * 1024.0 / static_cast<double>(r.points); }

/// One row of the comparison: every preconditioner on the same system.
std::string amg_row(double ratio, double h) {
  ProblemSpec spec = manufactured_robin_spec(h);
  spec.horizon = spec.epsilon = ratio * h;
  const auto ball = make_ball({0, 0, 0}, 0.5);
  reset_peak();
  const System sys = build_system(analytic_domain(*ball), spec);
  const double build_peak = resident().peak;
  std::vector<PreconditionerChoice> choices{PreconditionerChoice::multigrid};
  if (amg_available()) choices.insert(choices.end(), {PreconditionerChoice::amg, PreconditionerChoice::amg_surrogate});
  std::printf("%6.1f %9.6f %9zu %6.1f %7.2f |", ratio, h, sys.size(),
              static_cast<double>(sys.op->neighbour_count()) / static_cast<double>(sys.size()), build_peak);
  std::string csv;
  for (const PreconditionerChoice choice : choices) {
    const AmgRun r = amg_run(sys, choice);
    std::printf(" %4d %7.3f %7.3f %6.2f %5.0f %9.2e |", r.iterations, r.setup, r.solve, r.peak, extra_bytes_per_point(r), r.l2);
    std::fflush(stdout);
    char line[256];
    std::snprintf(line, sizeof line, "%g,%g,%zu,%g,%s,%d,%g,%g,%g,%g,%g,%g\n", ratio, h, r.points, r.neighbours, to_string(choice).c_str(),
                  r.iterations, r.setup, r.solve, build_peak, r.peak, extra_bytes_per_point(r), r.l2);
    csv += line;
  }
  std::printf("\n");
  return csv;
}

}  // namespace

int bench_solve_amg(double target_points, const std::vector<int>& inverse_spacings, const std::string& csv) {
  std::printf(
      "Preconditioners of CG to a relative residual of 1e-10, steady Robin problem on the ball R = 0.5 (manufactured data):\n"
      "multigrid (geometric), amg (BoomerAMG on the assembled nonlocal M), amg-surrogate (BoomerAMG on the 7-point surrogate)%s.\n"
      "Per preconditioner: iterations, set-up s, solve s (CG, set-up excluded), peak resident GiB during the solve, and the\n"
      "solve's own peak memory in bytes per point (preconditioner + CG vectors); 'build' is the system's peak GiB.\n",
      amg_available() ? "" : " [amg: unavailable, nlgeo is built without PETSc]");
  std::printf("%6s %9s %9s %6s %7s | %s\n", "d/h", "h", "points", "nb/row", "build",
              "multigrid: it set-up solve GiB B/pt L2 | amg: ... | amg-surrogate: ...");
  std::string rows;
  for (double ratio : {2.0, 3.0, 4.0})
    for (int inv_h : inverse_spacings) rows += amg_row(ratio, 1.0 / inv_h);
  if (target_points > 0.0 && std::find(inverse_spacings.begin(), inverse_spacings.end(), 64) == inverse_spacings.end())
    rows += amg_row(3.0, 1.0 / 64);
  if (target_points > 0.0) rows += amg_row(3.0, std::cbrt(4.0 / 3.0 * M_PI * 0.125 / target_points));
  if (!csv.empty()) {
    AtomicFile file(csv);
    file.stream() << "delta_over_h,h,points,neighbours_per_row,preconditioner,iterations,setup_s,solve_s,build_peak_gib,solve_peak_gib,"
                     "solve_bytes_per_point,l2\n"
                  << rows;
    file.commit();
  }
  return 0;
}

int bench_solve(double target_points, const std::string& csv) {
  std::FILE* out = stdout;
  std::printf(
      "CG iterations to a relative residual of 1e-10 against h at fixed delta/h, steady Robin problem on the ball R = 0.5,\n"
      "Jacobi and multigrid preconditioners side by side (solve seconds include the multigrid's set-up)\n");
  std::printf("%8s %10s %10s | %8s %8s %10s | %8s %8s %10s\n", "delta/h", "h", "points", "jacobi", "s", "L2", "multigrid", "s", "L2");
  std::string rows, preconditioner_rows, problem_rows;
  for (double ratio : {2.0, 3.0, 4.0})
    for (double inv_h : {16.0, 24.0, 32.0, 48.0, 64.0}) {
      const double h = 1.0 / inv_h;
      const Run j = robin_ball(h, ratio * h, PreconditionerChoice::jacobi);
      const Run m = robin_ball(h, ratio * h, PreconditionerChoice::multigrid);
      std::printf("%8.1f %10.5f %10zu | %8d %8.3f %10.3e | %8d %8.3f %10.3e\n", ratio, h, j.points, j.iterations, j.solve, j.l2,
                  m.iterations, m.solve, m.l2);
      std::fflush(stdout);
      char line[256];
      std::snprintf(line, sizeof line, "%g,%g,%g,%zu,%d,%g,%g,%d,%g,%g\n", ratio, ratio * h, h, j.points, j.iterations, j.solve, j.l2,
                    m.iterations, m.solve, m.l2);
      preconditioner_rows += line;
    }
  std::printf(
      "\nThe same for other data and time steps, delta = 3h: Jacobi | multigrid iterations at h = 1/16, 1/32, 1/48\n"
      "(the plate, 0.15 thick: at h = 1/48, 1/96, 1/144; the default scene's cow, 1.7 tall: at h = 0.06, 0.03, 0.02)\n");
  for (const char* problem : {"neumann", "value", "implicit", "crank-nicolson", "plate", "spot"}) {
    std::printf("  %-16s", problem);
    const std::string name = problem;
    const std::vector<double> spacings = name == "spot"    ? std::vector<double>{0.06, 0.03, 0.02}
                                         : name == "plate" ? std::vector<double>{1.0 / 48, 1.0 / 96, 1.0 / 144}
                                                           : std::vector<double>{1.0 / 16, 1.0 / 32, 1.0 / 48};
    for (const PreconditionerChoice choice : {PreconditionerChoice::jacobi, PreconditionerChoice::multigrid}) {
      for (double h : spacings) {
        const double its = iterations_for(problem, h, choice);
        std::printf(" %7.1f", its);
        char line[160];
        std::snprintf(line, sizeof line, "%s,%s,%g,%g\n", problem, to_string(choice).c_str(), h, its);
        problem_rows += line;
      }
      std::printf("%s", choice == PreconditionerChoice::jacobi ? "  |" : "\n");
      std::fflush(stdout);
    }
  }
  std::printf("\nCG iterations (Jacobi) against delta and h\n");
  std::printf("%8s %10s %8s %10s %10s %10s\n", "delta", "h", "delta/h", "points", "CG iters", "L2 error");
  for (double delta : {0.15, 0.075}) {
    for (double ratio : {3.0, 4.0, 6.0}) {
      const Run r = robin_ball(delta / ratio, delta, PreconditionerChoice::jacobi);
      std::fprintf(out, "%8.4f %10.5f %8.1f %10zu %10d %10.3e\n", delta, delta / ratio, ratio, r.points, r.iterations, r.l2);
      char line[256];
      std::snprintf(line, sizeof line, "iterations,%g,%g,%zu,%d,%g,,%g\n", delta, delta / ratio, r.points, r.iterations, r.build + r.solve,
                    r.l2);
      rows += line;
    }
  }
  // about target_points points inside the ball: (4/3)π R³ / h³ = N
  const double h = std::cbrt(4.0 / 3.0 * M_PI * 0.125 / target_points);
  std::printf(
      "\nSteady Robin solve on the ball, delta = 3h, h = %.5f (default formulation: consistent layer, cut cells; %s-preconditioned CG)\n",
      h, to_string(SolverOptions{}.preconditioner).c_str());
  const Run big = robin_ball(h, 3.0 * h);
  for (const auto& [name, seconds] : big.stages)
    std::printf("  %-24s %8.2f s%s\n", name.c_str(), seconds,
                name == "tangential correction" ? ("  (" + std::to_string(big.tangential_passes) + " fixed-point passes)").c_str() : "");
  std::printf("  %-24s %8.2f s  (%d CG iterations)\n", "solve", big.solve, big.iterations);
  std::printf("  points %zu, total %.2f s, peak memory %.2f GiB, L2 error %.3e\n", big.points, big.build + big.solve, peak_rss_gib(),
              big.l2);
  char line[256];
  std::snprintf(line, sizeof line, "ball,%g,%g,%zu,%d,%g,%g,%g\n", 3.0 * h, h, big.points, big.iterations, big.build + big.solve,
                peak_rss_gib(), big.l2);
  rows += line;
  if (!csv.empty()) {
    AtomicFile file(csv);
    file.stream() << "kind,delta,h,points,iterations,seconds,peak_gib,l2\n" << rows;
    file.commit();
    std::filesystem::path side(csv);
    side.replace_filename(side.stem().string() + "_preconditioners.csv");
    AtomicFile table(side);
    table.stream() << "delta_over_h,delta,h,points,jacobi_iterations,jacobi_solve_s,jacobi_l2,multigrid_iterations,multigrid_solve_s,"
                      "multigrid_l2\n"
                   << preconditioner_rows;
    table.commit();
    side.replace_filename(std::filesystem::path(csv).stem().string() + "_problems.csv");
    AtomicFile problems(side);
    problems.stream() << "problem,preconditioner,h,iterations_per_solve\n" << problem_rows;
    problems.commit();
  }
  return 0;
}

}  // namespace nlgeo::app
