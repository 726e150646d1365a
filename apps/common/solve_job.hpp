// The `solve` job: a scene through the planned stages (docs/design.md section 3) to VTK files and
// report.json, written atomically into the output directory.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include <nlgeo/geometry/uniform_grid.hpp>

#include "apps/common/scene.hpp"
#include "apps/common/terminal_progress.hpp"

namespace nlgeo::app {

/// The solution of a run as arrays, for callers that want values rather than files (the Python
/// module). Moved out of the finished run: filling it costs no copy.
struct SolveFields {
  /// The discretisation's points: active nodes of the grid, point a at points.position(a).
  ActiveSet points;
  /// u at each point at time `time` (the values of solution.vti, or of the last frame).
  std::vector<double> solution;
  double time = 0.0;
};

/// What a finished run produced.
struct SolveResult {
  /// The report (also written as DIR/report.json).
  nlohmann::json report;
  /// Files written into the output directory, report.json last.
  std::vector<std::string> files;
  /// The solution on the points; empty for a run that solves nothing (geometry or system only).
  std::optional<SolveFields> fields;
};

/// Runs the scene and writes its outputs into `out_dir` (created when missing).
///
/// Everything is first written into a hidden staging directory inside `out_dir` and moved into
/// place only when the whole run succeeded; on any error or interruption the staging directory is
/// removed, so a failed run leaves nothing that looks like a result (files of an earlier run stay).
/// Progress and warnings go to `progress`; Ctrl-C is polled between stages, every CG iteration
/// and every time step.
/// @throw SceneError (a region name no group or rule defines, data that no stage can evaluate),
///        ParameterError / InputError from the stages, OutputError when `out_dir` cannot be
///        written, ConvergenceError from the solver, Interrupted on Ctrl-C.
SolveResult run_solve(const Scene& scene, const std::filesystem::path& out_dir, Progress& progress);

}  // namespace nlgeo::app
