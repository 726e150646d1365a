// nlgeo solve SCENE [--set key=value]... [--out DIR] [--threads N] [--quiet]: a scene file through
// the planned stages to VTK files and report.json (apps/solve_job).
#include <tbb/global_control.h>

#include <iostream>
#include <memory>

#include <nlgeo/nonlocal/distributed.hpp>

#include "apps/cli/commands.hpp"
#include "apps/common/scene.hpp"
#include "apps/common/solve_job.hpp"
#include "apps/common/terminal_progress.hpp"

namespace nlgeo::app {
namespace {

struct SolveArgs {
  std::string scene;
  std::vector<std::string> set;
  std::string out;
  int threads = 0;
  bool quiet = false;
  bool plan_only = false;
};

}  // namespace

Command register_solve(CLI::App& app) {
  auto args = std::make_shared<SolveArgs>();
  CLI::App* cmd = app.add_subcommand("solve", "solve the diffusion problem of a scene file (TOML): VTK fields and report.json");
  cmd->add_option("SCENE", args->scene, "scene file (TOML; see docs/scenes.md)")->required();
  cmd->add_option("--set", args->set,
                  "override a scene key, e.g. --set discretization.h=0.02 --set 'problem.boundary[0].alpha=5'; repeatable")
      ->take_all();
  cmd->add_option("--out", args->out, "output directory (default: output.dir of the scene, else out/<scene name>)");
  cmd->add_option("--threads", args->threads, "worker threads (0: all cores)")->check(CLI::Range(0, 4096))->capture_default_str();
  cmd->add_flag("--quiet", args->quiet, "no progress or echo on stderr (errors are still printed)");
  cmd->footer(
      "Example: nlgeo solve data/scenes/spot_cooling.toml --set discretization.h=0.03 --out out/spot\n"
      "Writes DIR/solution.vti (or solution.pvd + frames for transient runs), geometry.vti for geometry-only scenes, "
      "and DIR/report.json. A failed or interrupted run writes nothing.\n\nScene keys (defaults and meanings: docs/scenes.md):\n" +
      scene_keys_summary());
  return [args]() {
    std::unique_ptr<tbb::global_control> threads;
    if (args->threads > 0) threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, args->threads);
    InterruptGuard guard;
    const Scene scene = load_scene(args->scene, args->set);
    const std::filesystem::path out = args->out.empty() ? scene.output.dir : std::filesystem::path(args->out);
    const MpiSession* mpi = MpiSession::current();
    Progress progress(progress_mode(args->quiet || (mpi != nullptr && mpi->rank() > 0)), std::cerr);  // rank 0 speaks for an MPI run
    run_solve(scene, out, progress);
    return 0;
  };
}

}  // namespace nlgeo::app
