// nlgeo bench solve: CG iterations against δ and h (at fixed δ they should not grow with 1/h: the
// nonlocal operator's spectrum is bounded by ~1/δ²), and a steady Robin solve on a 3D ball of
// about --points points with δ = 3h: wall time per stage and peak memory.
#include "apps/bench_solve.hpp"

#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "geometry/analytic_shapes.hpp"
#include "geometry/atomic_file.hpp"
#include "geometry/errors.hpp"
#include "nonlocal/problem.hpp"
#include "nonlocal/solver.hpp"
#include "nonlocal/verification.hpp"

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

Run robin_ball(double h, double delta) {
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
  const Solution sol = solve_steady(sys);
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

double peak_rss_gib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / (1024.0 * 1024.0);  // ru_maxrss is in KiB on Linux
}

}  // namespace

int bench_solve(double target_points, const std::string& csv) {
  std::FILE* out = stdout;
  std::printf("CG iterations (Jacobi-preconditioned, relative residual 1e-10) for a steady Robin problem on a ball of radius 0.5\n");
  std::printf("%8s %10s %8s %10s %10s %10s\n", "delta", "h", "delta/h", "points", "CG iters", "L2 error");
  std::string rows;
  for (double delta : {0.15, 0.075}) {
    for (double ratio : {3.0, 4.0, 6.0}) {
      const Run r = robin_ball(delta / ratio, delta);
      std::fprintf(out, "%8.4f %10.5f %8.1f %10zu %10d %10.3e\n", delta, delta / ratio, ratio, r.points, r.iterations, r.l2);
      char line[256];
      std::snprintf(line, sizeof line, "iterations,%g,%g,%zu,%d,%g,,%g\n", delta, delta / ratio, r.points, r.iterations, r.build + r.solve,
                    r.l2);
      rows += line;
    }
  }
  // about target_points points inside the ball: (4/3)π R³ / h³ = N
  const double h = std::cbrt(4.0 / 3.0 * M_PI * 0.125 / target_points);
  std::printf("\nSteady Robin solve on the ball, delta = 3h, h = %.5f (default formulation: consistent layer, cut cells)\n", h);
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
  }
  return 0;
}

}  // namespace nlgeo::app
