// nlgeo check MESH: diagnostics as JSON on stdout; exit 0 when a signed distance can be built.
#include <iostream>

#include "apps/commands.hpp"
#include "apps/json_report.hpp"
#include "apps/mesh_options.hpp"
#include "geometry/mesh_check.hpp"
#include "geometry/mesh_io.hpp"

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
                "remove degenerate faces, stitch coincident vertices, orient outward; report each and check the result");
  cmd->add_flag("!--no-self-intersections", args->self_intersections, "skip the self-intersection test (the slowest check)");
  cmd->add_option("--save", args->save, "write the (repaired) mesh here: .obj (regions as groups), .stl or .ply");
  return [args] {
    TriangleMesh mesh = load_mesh(args->mesh.path, args->mesh.load_options());
    MeshCheckOptions options;
    options.self_intersections = args->self_intersections;
    nlohmann::json out;
    out["file"] = args->mesh.path;
    if (args->repair) {
      out["before_repair"] = to_json(check_mesh(mesh, options));
      MeshRepairLog log;
      mesh = repair_mesh(mesh, MeshRepairOptions{}, &log);
      out["repairs"] = {{"removed_degenerate_faces", log.removed_degenerate},
                        {"stitched_vertices", log.merged_vertices},
                        {"flipped_triangles", log.flipped_triangles}};
    }
    const MeshReport report = check_mesh(mesh, options);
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
