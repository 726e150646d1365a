// nlgeo verify [example1|example2|example3|ball|torus|box|cylinder|box-turned|cylinder-turned|surface|mesh|all] [--json FILE] [--quick]:
// the refinement studies of nonlocal/verification as readable tables and the same numbers as JSON.
#include <algorithm>
#include <cstdio>
#include <iostream>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/surface_study.hpp>
#include <nlgeo/nonlocal/verification.hpp>

#include "apps/cli/commands.hpp"
#include "apps/common/json_report.hpp"
#include "apps/common/resource_paths.hpp"

namespace nlgeo::app {
namespace {

struct VerifyArgs {
  std::string which = "all";
  std::string json;
  bool quick = false;
  std::string data = data_dir().string();
};

nlohmann::json to_json(const VerifyRecord& r) {
  nlohmann::json j{{"example", r.example},
                   {"formulation", r.formulation},
                   {"reference", r.reference},
                   {"variant", r.variant},
                   {"dimension", r.dimension},
                   {"eps", r.epsilon},
                   {"delta", r.delta},
                   {"h", r.h},
                   {"dx_over_eps", r.h / r.epsilon},
                   {"moment_correction", r.moment_correction},
                   {"points", r.points},
                   {"l1", r.l1},
                   {"l2", r.l2},
                   {"linf", r.linf},
                   {"order_l1", r.order_l1},
                   {"order_l2", r.order_l2},
                   {"order_linf", r.order_linf},
                   {"iterations", r.iterations},
                   {"steps", r.steps},
                   {"neumann_c", r.neumann_c},
                   {"seconds", r.seconds}};
  if (r.l2_interior >= 0.0) j["l2_interior"] = r.l2_interior;
  if (r.linf_boundary >= 0.0) j["linf_boundary"] = r.linf_boundary;
  if (r.by_location.points[0] + r.by_location.points[1] > 0) {
    nlohmann::json where = nlohmann::json::object();
    for (int c = 0; c < 4; ++c) {
      const auto k = static_cast<std::size_t>(c);
      if (r.by_location.points[k] == 0) continue;
      where[location_name(c)] = {
          {"points", r.by_location.points[k]}, {"rms", r.by_location.rms[k]}, {"share_of_l2_squared", r.by_location.share[k]}};
    }
    j["error_by_location"] = where;
  }
  return j;
}

void print_table(const std::string& title, const std::vector<VerifyRecord>& records) {
  std::printf("\n%s\n", title.c_str());
  std::printf("%-12s %-10s %-7s %-20s %4s %9s %9s %9s %8s %10s %10s %10s %6s %6s %6s %10s %10s %7s\n", "example", "formul.", "ref",
              "variant", "mc", "eps", "delta", "h", "points", "L1", "L2", "Linf", "p(L1)", "p(L2)", "p(Linf)", "L2 inner", "Linf on G",
              "sec");
  for (const VerifyRecord& r : records) {
    char inner[32] = "", surface[32] = "";
    if (r.l2_interior >= 0.0) std::snprintf(inner, sizeof inner, "%10.3e", r.l2_interior);
    if (r.linf_boundary >= 0.0) std::snprintf(surface, sizeof surface, "%10.3e", r.linf_boundary);
    std::printf("%-12s %-10s %-7s %-20s %4s %9.4g %9.4g %9.4g %8zu %10.3e %10.3e %10.3e %6.2f %6.2f %6.2f %10s %10s %7.2f\n",
                r.example.c_str(), r.formulation.c_str(), r.reference.c_str(), r.variant.c_str(), r.moment_correction ? "on" : "off",
                r.epsilon, r.delta, r.h, r.points, r.l1, r.l2, r.linf, r.order_l1, r.order_l2, r.order_linf, inner, surface, r.seconds);
  }
  bool located = false;  // where the error lives, for the studies that measure it
  for (const VerifyRecord& r : records) located = located || r.by_location.points[2] > 0;
  if (located) std::printf("  RMS error by location (share of the squared L2 error):\n");
  for (const VerifyRecord& r : records) {
    if (!located) break;
    std::printf("  h = %-9.4g", r.h);
    for (int c = 0; c < 4; ++c)
      if (r.by_location.points[static_cast<std::size_t>(c)] > 0)
        std::printf("  %s %9.3e (%4.1f%%)", location_name(c), r.by_location.rms[static_cast<std::size_t>(c)],
                    100.0 * r.by_location.share[static_cast<std::size_t>(c)]);
    std::printf("\n");
  }
  std::fflush(stdout);
}

nlohmann::json to_json(const SurfaceErrors& e) {
  return {{"s_max", e.s_max},
          {"s_rms", e.s_rms},
          {"normal_max", e.normal_max},
          {"mean_curvature_rms", e.mean_curvature_rms},
          {"volume_relative", e.volume},
          {"area_relative", e.area},
          {"order_s", e.order_s},
          {"order_normal", e.order_normal},
          {"order_curvature", e.order_curvature},
          {"order_volume", e.order_volume}};
}

nlohmann::json to_json(const SurfaceRecord& r) {
  return {{"example", "surface-" + r.shape},
          {"n", r.n},
          {"edge", r.edge},
          {"triangles", r.triangles},
          {"samples", r.samples},
          {"flat", to_json(r.flat)},
          {"smooth", to_json(r.smooth)},
          {"seconds", r.seconds}};
}

void print_surface_table(const std::vector<SurfaceRecord>& records) {
  std::printf("\nA mesh of %s read as the polyhedron (flat) and as the smooth surface, against the true shape; samples within 0.05 of it\n",
              records.front().shape.c_str());
  std::printf("%4s %8s %7s | %-19s %-19s | %-19s %-19s | %-19s %-19s | %-19s %-19s\n", "n", "edge", "tris", "max|s-s*| flat", "smooth",
              "max|n-n*| flat", "smooth", "rms|H-H*| flat", "smooth", "|V-V*|/V* flat", "smooth");
  const auto cell = [](double e, double p) {
    static char buf[8][32];
    static int k = 0;
    k = (k + 1) % 8;
    std::snprintf(buf[k], sizeof buf[k], "%9.3e (%5.2f)", e, p);
    return buf[k];
  };
  for (const SurfaceRecord& r : records)
    std::printf("%4d %8.4f %7zu | %-19s %-19s | %-19s %-19s | %-19s %-19s | %-19s %-19s\n", r.n, r.edge, r.triangles,
                cell(r.flat.s_max, r.flat.order_s), cell(r.smooth.s_max, r.smooth.order_s), cell(r.flat.normal_max, r.flat.order_normal),
                cell(r.smooth.normal_max, r.smooth.order_normal), cell(r.flat.mean_curvature_rms, r.flat.order_curvature),
                cell(r.smooth.mean_curvature_rms, r.smooth.order_curvature), cell(r.flat.volume, r.flat.order_volume),
                cell(r.smooth.volume, r.smooth.order_volume));
  std::fflush(stdout);
}

int run_verify(const VerifyArgs& args) {
  const std::string w = args.which;
  const std::vector<std::string> edged{"box", "cylinder", "box-turned", "cylinder-turned"};
  if (w != "all" && w != "example1" && w != "example2" && w != "example3" && w != "ball" && w != "torus" && w != "mesh" && w != "surface" &&
      std::find(edged.begin(), edged.end(), w) == edged.end())
    throw ParameterError(
        "unknown verification '" + w +
        "'; use example1, example2, example3, ball, torus, box, cylinder, box-turned, cylinder-turned, surface, mesh or all");
  nlohmann::json surface_json = nlohmann::json::array();
  std::vector<VerifyRecord> all;
  auto add = [&](const std::string& title, std::vector<VerifyRecord> records) {
    print_table(title, records);
    all.insert(all.end(), records.begin(), records.end());
  };
  const bool q = args.quick;
  if (w == "all" || w == "example1")
    add("Example 1 (1D, -u'' = 2, Neumann): layer errors against u and against the formulation's u^eps",
        verify_example1(q ? std::vector<double>{0.1, 0.05} : std::vector<double>{0.1, 0.05, 0.025, 0.0125}));
  if (w == "all" || w == "example2")
    add("Example 2 (2D unit disc, Robin, kernel 12/pi r(1-r)): error against u* = e^x cos y",
        verify_example2(q ? std::vector<double>{0.2, 0.1} : std::vector<double>{0.2, 0.1, 0.05, 0.025}));
  if (w == "all" || w == "example3")
    add("Example 3 (1D transient to steady state, quintic, delta = eps): L1 error against u~ + c",
        verify_example3(q ? std::vector<double>{0.2, 0.1, 0.05} : std::vector<double>{0.2, 0.1, 0.05, 0.025, 0.0125},
                        q ? std::vector<double>{0.25} : std::vector<double>{0.25, 0.125}));
  const std::vector<double> hs = q ? std::vector<double>{1.0 / 16, 1.0 / 24} : std::vector<double>{1.0 / 16, 1.0 / 24, 1.0 / 32, 1.0 / 48};
  for (const std::string shape : {"ball", "torus"}) {
    if (w != "all" && w != shape) continue;
    for (const std::string data : {"robin", "neumann"})
      for (const std::string variant :
           {"consistent", "consistent-only", "consistent-cut", "constant", "constant-cell", "smooth-cell-jacobian"})
        add("3D " + shape + ", " + data + " data, u* = sin 2x + z cos 3y + xy, delta = eps = 3h, variant " + variant,
            verify_3d(shape, data, variant, hs));
  }
  const std::vector<double> edged_hs =
      q ? std::vector<double>{1.0 / 16, 1.0 / 24} : std::vector<double>{1.0 / 16, 1.0 / 24, 1.0 / 32, 1.0 / 48, 1.0 / 64};
  for (const std::string& shape : edged) {
    if (w != "all" && w != shape) continue;
    for (const std::string data : {"robin", "neumann"})
      for (const std::string variant : {"consistent", "consistent-unsplit"})
        add("3D " + shape + " (edges and corners), " + data + " data, u* = sin 2x + z cos 3y + xy, delta = eps = 3h, variant " + variant,
            verify_3d(shape, data, variant, edged_hs));
  }
  if (w == "all" || w == "surface") {
    for (const std::string shape : {"ball", "ellipsoid", "torus", "cylinder"}) {
      const std::vector<SurfaceRecord> records = surface_study(shape, q ? std::vector<int>{8, 16} : std::vector<int>{4, 8, 16, 32, 64});
      print_surface_table(records);
      for (const SurfaceRecord& r : records) surface_json.push_back(to_json(r));
    }
  }
  if (w == "all" || w == "mesh") {
    // The bundled CAD-like part (convex and concave edges, turned off the axes) and the cow.
    const std::string meshes = args.data + "/meshes/";
    const std::vector<double> bracket_hs =
        q ? std::vector<double>{1.0 / 16, 1.0 / 24} : std::vector<double>{1.0 / 16, 1.0 / 24, 1.0 / 32, 1.0 / 48, 1.0 / 64, 1.0 / 96};
    for (const std::string variant : {"consistent", "consistent-unsplit"})
      add("3D mesh l_bracket.obj, face normals (u* is the polyhedron's solution), Robin, delta = eps = 3h, variant " + variant,
          verify_mesh(meshes + "l_bracket.obj", "face", variant, bracket_hs));
    const std::vector<double> spot_hs =
        q ? std::vector<double>{1.0 / 16, 1.0 / 24} : std::vector<double>{1.0 / 16, 1.0 / 24, 1.0 / 32, 1.0 / 48, 1.0 / 64, 1.0 / 96};
    for (const std::string normals : {"face", "smooth", "surface"})
      add("3D mesh spot.obj, " + normals + " normals, Robin, delta = eps = 3h, variant consistent",
          verify_mesh(meshes + "spot.obj", normals, "consistent", spot_hs));
    // The smooth surface of meshes whose truth is known (u* is that surface's solution): an
    // ellipsoid, and a cylinder whose rims are creases.
    const std::vector<double> known_hs =
        q ? std::vector<double>{1.0 / 16, 1.0 / 24} : std::vector<double>{1.0 / 16, 1.0 / 24, 1.0 / 32, 1.0 / 48, 1.0 / 64};
    add("3D mesh of an ellipsoid (0.5, 0.35, 0.25; n = 16, 3 072 triangles) read as a smooth surface, Robin, delta = eps = 3h",
        verify_mesh(tessellate_ellipsoid({0.0, 0.0, 0.0}, {0.5, 0.35, 0.25}, 16), "ellipsoid-16", "surface", "consistent", known_hs));
    add("3D mesh of a cylinder (radius 0.4, height 0.8; 64 segments, rims kept sharp) read as a smooth surface, Robin, delta = eps = 3h",
        verify_mesh(tessellate_cylinder({0.0, 0.0, 0.0}, 0.4, 0.4, 64), "cylinder-64", "surface", "consistent", known_hs));
    // The smooth surface of a mesh of a smooth part (u* is that surface's solution).
    add("3D mesh torus.obj read as a smooth surface (its own normals), Robin, delta = eps = 3h, variant consistent",
        verify_mesh(meshes + "torus.obj", "surface", "consistent", q ? std::vector<double>{1.0 / 16, 1.0 / 24} : spot_hs));
  }
  if (!args.json.empty()) {
    nlohmann::json j = nlohmann::json::array();
    for (const VerifyRecord& r : all) j.push_back(to_json(r));
    for (const auto& r : surface_json) j.push_back(r);
    write_json_file(args.json, j);
  }
  return 0;
}

}  // namespace

Command register_verify(CLI::App& app) {
  auto args = std::make_shared<VerifyArgs>();
  CLI::App* sub = app.add_subcommand("verify", "refinement studies against the paper's examples and exact 3D solutions");
  sub->add_option("which", args->which,
                  "example1 | example2 | example3 | ball | torus | box | cylinder | box-turned | cylinder-turned | surface | mesh | all")
      ->capture_default_str();
  sub->add_option("--json", args->json, "also write the records as JSON to FILE");
  sub->add_flag("--quick", args->quick, "only the coarse end of each study (what the tests run)");
  sub->add_option("--data", args->data, "the data folder holding meshes/ (the mesh study)")->capture_default_str();
  return [args]() { return run_verify(*args); };
}

}  // namespace nlgeo::app
