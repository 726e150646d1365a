// nlgeo: level-set geometry and nonlocal diffusion on complex domains.
//
//   nlgeo check MESH [--repair OUT]     mesh diagnostics as JSON; non-zero exit if unusable
//   nlgeo sdf MESH --voxel H [...]      signed distance, normals, boundary layer, phase field
//   nlgeo solve SCENE [--set k=v]...    a scene file to VTK fields and report.json
//   nlgeo bench sdf                      run time against OpenVDB's bare meshToVolume
//   nlgeo verify [example|all]          refinement studies against exact solutions
#include <CLI/CLI.hpp>

#include <iostream>

#include "apps/commands.hpp"
#include "apps/progress.hpp"
#include "geometry/errors.hpp"

int main(int argc, char** argv) {
  CLI::App app{"nlgeo: signed distance fields, boundary layers and nonlocal diffusion on meshes"};
  app.require_subcommand(1);
  app.footer("Example: nlgeo sdf part.stl --voxel 0.01 --out part.vti --report part.json\n"
             "Run 'nlgeo SUBCOMMAND --help' for the options of each subcommand.");
  app.set_version_flag("--version", "nlgeo 0.1.0");
  const nlgeo::app::Command check = nlgeo::app::register_check(app);
  const nlgeo::app::Command sdf = nlgeo::app::register_sdf(app);
  const nlgeo::app::Command bench = nlgeo::app::register_bench(app);
  const nlgeo::app::Command verify = nlgeo::app::register_verify(app);
  const nlgeo::app::Command solve = nlgeo::app::register_solve(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    if (app.got_subcommand("check")) return check();
    if (app.got_subcommand("sdf")) return sdf();
    if (app.got_subcommand("bench")) return bench();
    if (app.got_subcommand("verify")) return verify();
    if (app.got_subcommand("solve")) return solve();
  } catch (const nlgeo::app::Interrupted& e) {
    std::cerr << "nlgeo: error: " << e.what() << '\n';
    return 130;
  } catch (const nlgeo::Error& e) {
    std::cerr << "nlgeo: error: " << e.what() << '\n';
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "nlgeo: internal error: " << e.what() << " (please report this with the input that caused it)\n";
    return 3;
  }
  return 2;
}
