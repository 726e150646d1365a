// nlgeo check MESH: diagnostics as JSON on stdout; exit 0 when a signed distance can be built.
#include <iostream>

#include "apps/commands.hpp"
#include "apps/json_report.hpp"
#include "apps/mesh_options.hpp"
#include "geometry/mesh_check.hpp"
#include "geometry/mesh_io.hpp"
#include "geometry/mesh_preparation.hpp"

namespace nlgeo::app {

Command register_check(CLI::App& app) {
  struct Args {
    MeshArgs mesh;
    bool repair = false;
    std::string save;
    bool self_intersections = true;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("check", "mesh diagnostics as JSON; non-zero exit when unusable for a signed distance");
  add_mesh_options(*cmd, args->mesh);
  cmd->add_flag("--repair", args->repair,
                "prepare the mesh as solve does with geometry.repair: absorb faces with no area, stitch cracks, orient every "
                "piece outward, fill every hole, remove faces buried in overlaps; report each change and check the result");
  cmd->add_flag("!--no-self-intersections", args->self_intersections, "skip the self-intersection test (the slowest check)");
  cmd->add_option("--save", args->save, "write the (repaired) mesh here: .obj (regions as groups), .stl or .ply");
  return [args] {
    TriangleMesh mesh = load_mesh(args->mesh.path, args->mesh.load_options());
    const MeshCheckOptions options{.self_intersections = args->self_intersections};
    nlohmann::json out;
    out["file"] = args->mesh.path;
    MeshReport report = check_mesh(mesh, options);
    if (args->repair && report.usable_for_signed_distance) {
      out["before_repair"] = to_json(report);
      PreparedMesh prepared =
          prepare_mesh(std::move(mesh), args->mesh.path, {.repair = true, .self_intersections = args->self_intersections});
      out["repairs"] = to_json(prepared.log);
      out["changes"] = prepared.changes;
      mesh = std::move(prepared.mesh);
      report = std::move(prepared.check);
    }
    if (!args->save.empty()) {
      save_mesh(args->save, mesh);
      out["saved"] = args->save;
    }
    out["mesh"] = to_json(report);
    std::cout << out.dump(2) << '\n';
    if (!report.usable_for_signed_distance) {
      std::cerr << "nlgeo: error: mesh '" << args->mesh.path << "' is not usable for a signed distance: " << report.unusable_reason << '\n';
      return 1;
    }
    return 0;
  };
}

}  // namespace nlgeo::app
