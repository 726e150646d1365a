// The one progress and interruption hook (geometry/progress.hpp) as each long library call uses it:
// the stages it names, fractions in [0, 1] that reach 1, units that count, and an exception thrown
// from the hook that stops the call and comes out of it unchanged.
#include <gtest/gtest.h>

#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/progress.hpp>
#include <nlgeo/nonlocal/problem.hpp>
#include <nlgeo/nonlocal/solver.hpp>

#include "apps/common/terminal_progress.hpp"

namespace nlgeo {
namespace {

/// Records every event by stage (thread-safe: the build's loops report from workers).
struct Recorder {
  struct Seen {
    int calls = 0;
    double max_fraction = -1.0;
    long max_done = -1;
    long total = -1;
    bool out_of_range = false;
  };
  std::mutex mutex;
  std::map<std::string, Seen> stages;
  ProgressFn hook() {
    return [this](const ProgressEvent& e) {
      const std::lock_guard<std::mutex> lock(mutex);
      Seen& s = stages[std::string(e.stage)];
      ++s.calls;
      s.out_of_range = s.out_of_range || e.fraction > 1.0 || (e.fraction < 0.0 && e.fraction != -1.0);
      s.max_fraction = std::max(s.max_fraction, e.fraction);
      s.max_done = std::max(s.max_done, e.done);
      s.total = e.total;
    };
  }
};

/// Thrown from a hook: a caller's own exception type, to see it come out unchanged.
struct Stop {};

ProblemSpec robin_ball(double h) {
  ProblemSpec spec;
  spec.spacing = h;
  spec.horizon = 3.0 * h;
  BoundaryCondition bc;
  bc.kind = BoundaryKind::robin;
  bc.alpha = 1.0;
  bc.ambient = [](const Vec3& p, const Vec3&, double) { return p[0]; };
  spec.boundary = {bc};
  return spec;
}

TEST(ProgressEvent, DescribeSaysStageUnitsAndWatchedQuantity) {
  EXPECT_EQ(describe(ProgressEvent("the output")), "the output");
  EXPECT_EQ(describe(ProgressEvent("conjugate gradients", 0.4, 120, -1, "iterations", "residual", 3.2e-7)),
            "conjugate gradients: 120 iterations, residual 3.2e-07");
  EXPECT_EQ(describe(ProgressEvent("time stepping", 0.12, 120, 1000, "steps", "t", 0.24)), "time stepping: 120 of 1000 steps, t 0.24");
}

TEST(ProgressEvent, DistanceBandReportsExactDistancesToTheEndAndStopsOnThrow) {
  const TriangleMesh ball = tessellate_ball({0.0, 0.0, 0.0}, 1.0, 3);
  const DistanceBandOptions options{.voxel = 0.05, .half_width = 0.15};
  Recorder seen;
  build_distance_band(ball, options, nullptr, seen.hook());
  ASSERT_EQ(seen.stages.count("exact distances"), 1U);
  EXPECT_FALSE(seen.stages["exact distances"].out_of_range);
  EXPECT_DOUBLE_EQ(seen.stages["exact distances"].max_fraction, 1.0);
  EXPECT_THROW(build_distance_band(ball, options, nullptr, [](const ProgressEvent&) { throw Stop{}; }), Stop);
}

TEST(ProgressEvent, BuildSystemReportsItsLoopsAndStopsOnThrow) {
  const auto ball = make_ball({0.0, 0.0, 0.0}, 0.5);
  Recorder seen;
  build_system(analytic_domain(*ball), robin_ball(1.0 / 12), seen.hook());
  for (const char* stage : {"sampling the geometry", "tangential correction", "boundary layer"}) {
    ASSERT_EQ(seen.stages.count(stage), 1U) << stage;
    EXPECT_FALSE(seen.stages[stage].out_of_range) << stage;
  }
  EXPECT_DOUBLE_EQ(seen.stages["sampling the geometry"].max_fraction, 1.0);
  EXPECT_DOUBLE_EQ(seen.stages["boundary layer"].max_fraction, 1.0);
  EXPECT_THROW(build_system(analytic_domain(*ball), robin_ball(1.0 / 12), [](const ProgressEvent&) { throw Stop{}; }), Stop);
}

TEST(ProgressEvent, SolversCountIterationsAndStepsAndStopOnThrow) {
  const auto ball = make_ball({0.0, 0.0, 0.0}, 0.5);
  const System sys = build_system(analytic_domain(*ball), robin_ball(1.0 / 12));
  Recorder seen;
  SolverOptions so;
  so.progress = seen.hook();
  const Solution sol = solve_steady(sys, so);
  const Recorder::Seen& cg = seen.stages["conjugate gradients"];
  EXPECT_EQ(cg.calls, sol.report.total_iterations);
  EXPECT_EQ(cg.max_done, sol.report.iterations);
  EXPECT_DOUBLE_EQ(cg.max_fraction, 1.0);  // converged: every decade to the tolerance came down
  EXPECT_FALSE(cg.out_of_range);
  so.progress = [](const ProgressEvent&) { throw Stop{}; };
  EXPECT_THROW(solve_steady(sys, so), Stop);

  TransientOptions to;
  to.t_end = 0.01;
  to.progress = seen.hook();
  std::vector<double> u(sys.size(), 0.0);
  const TransientReport tr = solve_transient(sys, u, to);
  const Recorder::Seen& steps = seen.stages["time stepping"];
  EXPECT_EQ(steps.calls, tr.steps);
  EXPECT_EQ(steps.max_done, tr.steps);
  EXPECT_EQ(steps.total, tr.steps);
  EXPECT_DOUBLE_EQ(steps.max_fraction, 1.0);
  to.progress = [](const ProgressEvent&) { throw Stop{}; };
  EXPECT_THROW(solve_transient(sys, u, to), Stop);
}

// The terminal's line for a stage gives the stage's whole time, however many parts (the library's
// loops, each with its own fractions and time left) it ran: the report's figure, not the last part's.
TEST(TerminalProgress, StageLineTimesTheWholeStageNotItsLastPart) {
  std::ostringstream out;
  app::Progress progress(app::ProgressMode::plain, out, [](const ProgressEvent&) {});
  progress.begin("points, operator and boundary layer");
  const ProgressFn hook = progress.hook();
  hook(ProgressEvent{"sampling the geometry", 0.5});
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  hook(ProgressEvent{"boundary layer", 0.5});  // a new part: its own time left
  progress.end("done");
  const std::string text = out.str();
  const std::size_t at = text.find("points, operator and boundary layer: done, ");
  ASSERT_NE(at, std::string::npos) << text;
  const double seconds = std::stod(text.substr(at + std::string("points, operator and boundary layer: done, ").size()));
  EXPECT_GE(seconds, 0.35) << text;  // the last part alone took < 0.05 s
}

}  // namespace
}  // namespace nlgeo
