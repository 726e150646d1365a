// nlgeo: level-set geometry and nonlocal diffusion on complex domains.
//
//   nlgeo check MESH [--repair OUT]     mesh diagnostics as JSON; non-zero exit if unusable
//   nlgeo sdf MESH --voxel H [...]      signed distance, normals, boundary layer, phase field
//   nlgeo solve SCENE [--set k=v]...    a scene file to VTK fields and report.json
//   nlgeo bench sdf                      run time against OpenVDB's bare meshToVolume
//   nlgeo verify [example|all]          refinement studies against exact solutions
//   mpirun -n P nlgeo solve SCENE [-- PETSC_OPTIONS]   the same on P MPI ranks (nonlocal/distributed)
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstring>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/distributed.hpp>

#include "apps/cli/commands.hpp"
#include "apps/common/resource_paths.hpp"
#include "apps/common/terminal_progress.hpp"

namespace {

/// Exit codes, one per class of failure (docs/usage.md, "Exit codes and bad input").
enum Exit : int {
  input_error = 1,      // a file (mesh, scene) that cannot be read or used
  usage_error = 2,      // a wrong command line
  parameter_error = 3,  // a value out of range, on the command line or in a scene
  output_error = 4,     // an output that cannot be written
  internal_error = 70,  // a bug: please report it
};

/// The exit code of a refusal's class; a signal's is 128 + its number, as a shell reports it.
int exit_code_of(const nlgeo::Error& e) {
  if (const auto* stop = dynamic_cast<const nlgeo::app::Interrupted*>(&e)) return 128 + stop->signal();
  if (dynamic_cast<const nlgeo::ParameterError*>(&e) != nullptr) return parameter_error;
  if (dynamic_cast<const nlgeo::OutputError*>(&e) != nullptr) return output_error;
  return input_error;
}

/// The arguments after the first "--": PETSc's options of an MPI run (-ksp_monitor, -log_view).
/// argc is cut there.
std::vector<std::string> petsc_options(int& argc, char** argv) {
  std::vector<std::string> out;
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--") == 0) {
      out.assign(argv + i + 1, argv + argc);
      argc = i;
      break;
    }
  return out;
}

/// An MPI run's session for `nlgeo solve` under an MPI launcher; nothing otherwise. PETSc
/// options without a launcher, or another subcommand under one, are a wrong command line.
bool start_mpi(int argc, char** argv, const std::vector<std::string>& options) {
  const bool solve = argc >= 2 && std::strcmp(argv[1], "solve") == 0;
  if (!nlgeo::launched_by_mpi()) {
    if (!options.empty())
      throw nlgeo::ParameterError("options after -- (" + options.front() +
                                  " ...) are PETSc's and apply to MPI runs only: mpirun -n P nlgeo solve SCENE -- " + options.front());
    return false;
  }
  if (!solve) throw nlgeo::ParameterError("only 'nlgeo solve' runs on several MPI ranks; run the other subcommands without mpirun");
  nlgeo::MpiSession::start(options);
  return true;
}

/// An error's line: on rank 0 as always, on the other ranks of an MPI run with their rank.
std::string error_prefix() {
  const nlgeo::MpiSession* mpi = nlgeo::MpiSession::current();
  if (mpi == nullptr || mpi->rank() == 0) return "nlgeo: ";
  return "nlgeo (rank " + std::to_string(mpi->rank()) + " of " + std::to_string(mpi->size()) + "): ";
}

/// A command-line error as one line, like every other refusal.
std::string usage_message(const CLI::App* app, const CLI::Error& e) {
  std::string where = "nlgeo";
  for (const CLI::App* sub : app->get_subcommands()) where += " " + sub->get_name();
  return "nlgeo: error: " + std::string(e.what()) + "; run '" + where + " --help' for the options\n";
}

}  // namespace

namespace {

int run(int argc, char** argv) {
  CLI::App app{"nlgeo: signed distance fields, boundary layers and nonlocal diffusion on meshes"};
  app.require_subcommand(1);
  app.failure_message(usage_message);
  app.footer(
      "Example: nlgeo sdf part.stl --voxel 0.01 --out part.vti --report part.json\n"
      "MPI: mpirun -n P nlgeo solve SCENE [-- PETSc options, e.g. -ksp_monitor -log_view]\n"
      "Run 'nlgeo SUBCOMMAND --help' for the options of each subcommand.\n"
      "Exit codes: 0 done, 1 an input file cannot be used, 2 a wrong command line, 3 a value out of range,\n"
      "4 an output cannot be written, 130/143 interrupted by Ctrl-C/SIGTERM, 70 an internal error.");
  app.set_version_flag("--version",
                       "nlgeo 0.1.0\ndata: " + nlgeo::app::data_dir().string() + "\nscripts: " + nlgeo::app::scripts_dir().string());
  const nlgeo::app::Command check = nlgeo::app::register_check(app);
  const nlgeo::app::Command sdf = nlgeo::app::register_sdf(app);
  const nlgeo::app::Command bench = nlgeo::app::register_bench(app);
  const nlgeo::app::Command verify = nlgeo::app::register_verify(app);
  const nlgeo::app::Command solve = nlgeo::app::register_solve(app);
  const auto subcommands = app.get_subcommands([](const CLI::App*) { return true; });
  const bool known =
      argc >= 2 && std::any_of(subcommands.begin(), subcommands.end(), [&](const CLI::App* sub) { return sub->get_name() == argv[1]; });
  if (argc >= 2 && argv[1][0] != '-' && !known) {
    std::cerr << "nlgeo: error: unknown subcommand '" << argv[1] << "'; choose check, sdf, solve, verify or bench (nlgeo --help)\n";
    return usage_error;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    app.exit(e);
    // A value the option refuses (out of its range or set, not a number) is a value out of
    // range like --voxel 0; an unknown flag, a missing value or argument is a wrong command line.
    const bool value = dynamic_cast<const CLI::ValidationError*>(&e) != nullptr || dynamic_cast<const CLI::ConversionError*>(&e) != nullptr;
    return value ? parameter_error : usage_error;
  }
  if (app.got_subcommand("check")) return check();
  if (app.got_subcommand("sdf")) return sdf();
  if (app.got_subcommand("bench")) return bench();
  if (app.got_subcommand("verify")) return verify();
  if (app.got_subcommand("solve")) return solve();
  return usage_error;
}

}  // namespace

int main(int argc, char** argv) {
  int code = 0;
  std::string message;
  try {
    const std::vector<std::string> petsc = petsc_options(argc, argv);
    start_mpi(argc, argv, petsc);
    code = run(argc, argv);
  } catch (const nlgeo::Error& e) {
    message = error_prefix() + "error: " + e.what() + "\n";
    code = exit_code_of(e);
  } catch (const std::exception& e) {
    message = error_prefix() + "internal error: " + e.what() + " (please report this with the input that caused it)\n";
    code = internal_error;
  }
  // An MPI run whose ranks all fail alike (a bad scene) says so once, on rank 0.
  const std::optional<int> rank0 = nlgeo::MpiSession::settle(code);
  const bool said_by_rank0 = rank0 && *rank0 != 0 && nlgeo::MpiSession::current()->rank() > 0;
  if (!message.empty() && !said_by_rank0) std::cerr << message << std::flush;  // one write: ranks' lines do not interleave
  nlgeo::MpiSession::finish(code);
  return code;
}
