// nlgeo check MESH: diagnostics as JSON on stdout; exit 0 when a signed distance can be built.
#include <iostream>

#include <nlgeo/geometry/band_field.hpp>
#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/mesh_check.hpp>
#include <nlgeo/geometry/mesh_io.hpp>
#include <nlgeo/geometry/mesh_preparation.hpp>

#include "apps/cli/commands.hpp"
#include "apps/cli/mesh_options.hpp"
#include "apps/common/json_report.hpp"

namespace nlgeo::app {
namespace {

nlohmann::json feature_json(const ThinFeature& f, double below, const char* width_key) {
  nlohmann::json j = {{"ridge_nodes", f.nodes}};
  if (f.nodes > 0) {
    j[width_key] = 2.0 * f.half_thickness;
    j["where"] = {f.where[0], f.where[1], f.where[2]};
  }
  j["below"] = 2.0 * below;
  return j;
}

// Walls and gaps a solve with horizon δ meets, found as solve finds them: ridges of the depth (of
// the distance outside) on a band of the prepared mesh, at a voxel of δ/3 (at most a 200th of the
// diagonal's length for speed), shallower than δ (walls) or δ/2 (gaps).
nlohmann::json thin_features(const TriangleMesh& mesh, double horizon) {
  const PreparedMesh prepared = prepare_mesh(mesh, "mesh", {.repair = false, .self_intersections = false});
  const double diagonal = bounding_box(prepared.mesh).diagonal();
  const double delta = horizon > 0.0 ? horizon : 0.03 * diagonal;
  const double voxel = std::max(delta / 3.0, diagonal / 600.0);
  const DistanceBand band = build_distance_band(prepared.mesh, {.voxel = voxel, .half_width = delta + 2.0 * voxel});
  const ThinFeature walls = thinnest_feature(band, delta, FeatureSide::inside);
  const ThinFeature gaps = thinnest_feature(band, 0.5 * delta, FeatureSide::outside);
  return {{"horizon", delta},
          {"voxel", voxel},
          {"walls", feature_json(walls, delta, "thickness")},
          {"gaps", feature_json(gaps, 0.5 * delta, "width")},
          {"note",
           "walls thinner than 2 horizon and gaps narrower than it, where the depth (the distance outside) has a ridge: "
           "ridge_nodes counts them on a band of this voxel, `where` is the thinnest; --horizon sets the horizon"}};
}

}  // namespace

Command register_check(CLI::App& app) {
  struct Args {
    MeshArgs mesh;
    bool repair = false;
    std::string save;
    bool self_intersections = true;
    double horizon = 0.0;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("check", "mesh diagnostics as JSON; non-zero exit when unusable for a signed distance");
  add_mesh_options(*cmd, args->mesh);
  cmd->add_flag("--repair", args->repair,
                "prepare the mesh as solve does with geometry.repair: absorb faces with no area, stitch cracks, orient every "
                "piece outward, fill every hole, remove faces buried in overlaps; report each change and check the result");
  cmd->add_flag("!--no-self-intersections", args->self_intersections, "skip the self-intersection test (the slowest check)");
  cmd->add_option("--save", args->save, "write the (repaired) mesh here: .obj (regions as groups), .stl or .ply");
  cmd->add_option("--horizon", args->horizon,
                  "report walls thinner than 2 x this and gaps narrower than it (world units; 0: 3% of the bounding box's "
                  "diagonal), as a solve with this horizon delta would meet them")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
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
    if (report.usable_for_signed_distance) out["thin_features"] = thin_features(mesh, args->horizon);
    std::cout << out.dump(2) << '\n';
    if (!report.usable_for_signed_distance) {
      std::cerr << "nlgeo: error: mesh '" << args->mesh.path << "' is not usable for a signed distance: " << report.unusable_reason << '\n';
      return 1;
    }
    return 0;
  };
}

}  // namespace nlgeo::app
