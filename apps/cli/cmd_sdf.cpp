// nlgeo sdf MESH --voxel H: signed distance band, normals, boundary layer and phase field,
// written as .vti/.vtp (ParaView) or .vdb (OpenVDB), with a JSON report.
#include <tbb/global_control.h>

#include <chrono>
#include <iostream>
#include <memory>

#include <nlgeo/geometry/atomic_file.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/mesh_check.hpp>
#include <nlgeo/geometry/named_enum.hpp>
#include <nlgeo/geometry/vdb_band.hpp>
#include <nlgeo/geometry/vdb_writer.hpp>
#include <nlgeo/geometry/vtk_writer.hpp>

#include "apps/cli/commands.hpp"
#include "apps/cli/mesh_options.hpp"
#include "apps/common/json_report.hpp"
#include "apps/common/sdf_job.hpp"
#include "apps/common/terminal_progress.hpp"

namespace nlgeo::app {
namespace {

using Clock = std::chrono::steady_clock;

struct SdfArgs {
  MeshArgs mesh;
  double voxel = 0.0;
  double band = 0.0;
  double epsilon = 0.0;
  double horizon = 0.0;
  double sigma = 1.0;
  std::string backend = "exact";
  std::string surface = "flat";
  double crease_angle = 30.0;
  std::string sign = "auto";
  std::string kernel = "constant";
  std::string phase = "clamp";
  std::vector<std::string> fields;  // empty: the backend's default
  std::string out;
  std::string report;
  int threads = 0;
  bool no_curvature = false;
  bool no_self_intersections = false;
  bool repair = false;
  bool quiet = false;
};

/// How a field is stored in VTK files: distances and closest points keep double precision (they
/// are the product), region ids are integers, and fields only looked at (normals, layer, phase,
/// curvature) are single precision, which halves the size of a dense .vti.
DenseArray::Kind storage_kind(const std::string& field) {
  if (field == "region") return DenseArray::Kind::Int32;
  if (field == "sdf" || field == "closest_point") return DenseArray::Kind::Float64;
  return DenseArray::Kind::Float32;
}

/// A field as VTK stores it, with its storage precision.
DenseArray to_dense_array(const GridField& field, std::vector<double> values) {
  DenseArray a;
  a.name = field.name;
  a.components = field.components;
  a.values = std::move(values);
  a.kind = storage_kind(field.name);
  return a;
}

/// Dense fill for inactive nodes: the sign is known everywhere (flood-filled tiles), so s is
/// ±(band half width) and φ is 1 inside, 0 outside; other fields are zero (region −1).
std::vector<DenseArray> dense_arrays(const SdfResult& result) {
  const DistanceBand& band = result.band;
  const UniformGrid& grid = band.active.grid;
  const double background = band.vdb_half_width_voxels * grid.spacing;
  const auto nodes = static_cast<std::size_t>(grid.node_count());
  std::vector<std::int8_t> sign;  // per node, only when a field needs it off the band
  std::vector<char> active;
  std::vector<DenseArray> arrays;
  for (const GridField& f : result.fields) {
    std::vector<double> dense = expand_to_dense(band.active, f, f.name == "region" ? -1.0 : 0.0);
    if (f.name == "sdf" || f.name == "phase") {
      if (sign.empty()) {
        sign = band.vdb->node_signs();
        active.assign(nodes, 0);
        for (std::int64_t node : band.active.nodes) active[static_cast<std::size_t>(node)] = 1;
      }
      for (std::size_t i = 0; i < nodes; ++i) {
        if (active[i]) continue;
        dense[i] = f.name == "sdf" ? sign[i] * background : (sign[i] < 0 ? 1.0 : 0.0);
      }
    }
    arrays.push_back(to_dense_array(f, std::move(dense)));
  }
  return arrays;
}

std::string bad_extension(const std::string& out) {
  return "--out: output '" + out +
         "' must end in .vti (ParaView ImageData of the box), .vtp (ParaView points of the band) or .vdb (OpenVDB)";
}

void write_outputs(const SdfResult& result, const SdfArgs& args) {
  const std::filesystem::path out(args.out);
  const std::string ext = out.extension().string();
  const DistanceBand& band = result.band;
  if (ext == ".vti") {
    constexpr std::int64_t max_dense = 400'000'000;
    if (band.active.grid.node_count() > max_dense)
      throw ParameterError("a dense .vti of " + std::to_string(band.active.grid.node_count()) +
                           " nodes is too large; write .vdb (sparse) or use a larger --voxel");
    write_vti(out, band.active.grid, dense_arrays(result));
  } else if (ext == ".vdb") {
    std::vector<VdbField> fields;
    for (const GridField& f : result.fields) {
      VdbField v{.name = f.name,
                 .components = f.components,
                 .values = f.values,
                 .integer = f.name == "region",
                 .level_set = f.name == "sdf",
                 .background = f.name == "sdf" ? band.vdb_half_width_voxels * band.active.grid.spacing : 0.0};
      fields.push_back(std::move(v));
    }
    write_vdb(out, band.active, fields);
  } else if (ext == ".vtp") {
    // The band alone as a point set: memory and file size follow the band, not the box.
    std::vector<Vec3> points(band.active.size());
    for (std::size_t a = 0; a < points.size(); ++a) points[a] = band.active.position(a);
    std::vector<DenseArray> arrays;
    for (const GridField& f : result.fields) arrays.push_back(to_dense_array(f, f.values));
    write_vtp_points(out, points, arrays);
  } else {
    throw ParameterError(bad_extension(args.out));
  }
}

/// The command itself: refuse unwritable outputs, load, run the job, write, report.
int run_sdf_command(const SdfArgs& args) {
  std::unique_ptr<tbb::global_control> threads;
  if (args.threads > 0)
    threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(args.threads));
  // Refuse unwritable outputs before doing any work.
  auto writable = [](const std::string& flag, const std::string& path) {
    try {
      ensure_writable_target(path);
    } catch (const OutputError& e) {
      throw OutputError(flag + ": " + e.what());
    }
  };
  if (!args.out.empty()) {
    const std::string ext = std::filesystem::path(args.out).extension().string();
    if (ext != ".vti" && ext != ".vdb" && ext != ".vtp") throw ParameterError(bad_extension(args.out));
    writable("--out", args.out);
  }
  if (!args.report.empty()) writable("--report", args.report);
  const auto start = Clock::now();
  TriangleMesh mesh = load_mesh(args.mesh.path, args.mesh.load_options());
  const double load_seconds = std::chrono::duration<double>(Clock::now() - start).count();

  SdfSettings settings;
  settings.voxel = args.voxel;
  settings.band = args.band;
  settings.horizon = args.horizon;
  settings.backend = parse_distance_backend(args.backend);
  settings.surface = parse_surface_choice(args.surface);
  settings.crease_angle = args.crease_angle;
  settings.sign = parse_sign_source(args.sign);
  settings.layer = {.kernel = parse_layer_kernel(args.kernel), .epsilon = args.epsilon, .sigma = args.sigma};
  settings.phase = parse_phase_field(args.phase);
  settings.fields = args.fields;
  settings.curvature = !args.no_curvature;
  // The winding-number sign of an open mesh assumes consistent orientation: the preparation
  // orients every mesh; --repair also removes degenerate faces and stitches cracks.
  settings.preparation = {.repair = args.repair, .self_intersections = !args.no_self_intersections};
  settings.name = args.mesh.path;
  InterruptGuard guard;  // Ctrl-C and SIGTERM stop the job cleanly: no output, exit 130 or 143
  settings.progress = interrupt_on_signal;
  if (!args.quiet)
    std::cerr << "nlgeo sdf: " << args.mesh.path << ", " << mesh.triangles.size() << " triangles, voxel " << args.voxel << ", backend "
              << args.backend << '\n';
  SdfResult result = run_sdf(std::move(mesh), settings);
  result.report["file"] = args.mesh.path;
  result.report["repairs"] = to_json(result.prepared.log);  // orientation always, the rest with --repair
  if (!args.quiet)
    for (const std::string& w : result.warnings) std::cerr << "nlgeo: warning: " << w << '\n';
  result.report["stages"].insert(result.report["stages"].begin(),
                                 nlohmann::json::object({{"stage", "mesh-load"}, {"status", "run"}, {"seconds", load_seconds}}));
  auto t0 = Clock::now();
  InterruptGuard::check("the output");
  if (!args.out.empty()) {
    write_outputs(result, args);
    result.report["output"] = args.out;
  }
  // A signal while the files were written: they are complete, but the run was stopped.
  auto abandon_if_interrupted = [&](const std::vector<std::string>& written) {
    if (!InterruptGuard::requested()) return;
    std::error_code ec;
    for (const std::string& f : written)
      if (!f.empty()) std::filesystem::remove(f, ec);
    InterruptGuard::check("the output");
  };
  abandon_if_interrupted({args.out});
  result.report["stages"].push_back({{"stage", "output"},
                                     {"status", args.out.empty() ? "skipped" : "run"},
                                     {"seconds", std::chrono::duration<double>(Clock::now() - t0).count()}});
  result.report["total_seconds"] = std::chrono::duration<double>(Clock::now() - start).count();
  if (!args.report.empty()) {
    write_json_file(args.report, result.report);
    abandon_if_interrupted({args.out, args.report});
  } else if (!args.quiet || args.out.empty()) {
    std::cout << result.report.dump(2) << '\n';
  }
  if (!args.quiet) {
    const AreaIdentity& a = result.area;
    std::cerr << "nlgeo sdf: " << result.band.active.size() << " active voxels; area identity " << a.layer_sum << " vs mesh area "
              << a.exact_area << " (" << 100.0 * a.relative_error << "%";
    if (a.corrected) std::cerr << ", curvature-corrected " << 100.0 * a.relative_error_corrected << "%";
    std::cerr << ")";
    if (!args.out.empty()) std::cerr << "; wrote " << args.out;
    std::cerr << '\n';
  }
  return 0;
}

}  // namespace

Command register_sdf(CLI::App& app) {
  auto args = std::make_shared<SdfArgs>();
  CLI::App* cmd = app.add_subcommand("sdf", "signed distance field, normals, boundary layer and phase field of a mesh");
  add_mesh_options(*cmd, args->mesh);
  cmd->add_option("--voxel", args->voxel, "voxel size h, world units (required)")->required();
  cmd->add_option("--band", args->band, "band half-width, world units; default: max(epsilon x layer support, horizon) + 2 voxels");
  cmd->add_option("--horizon", args->horizon, "nonlocal horizon delta the band must cover, world units (default 0: none)");
  cmd->add_option("--backend", args->backend, "exact: exact closest-point distances in the OpenVDB band; vdb: OpenVDB values")
      ->check(CLI::IsMember(enum_names<DistanceBackend>(kDistanceBackends)))
      ->capture_default_str();
  cmd->add_option("--surface", args->surface,
                  "flat: the distance to the mesh itself; smooth: to the smooth surface through its vertices (creases above "
                  "--crease-angle kept); auto: smooth for a closed, consistently oriented mesh")
      ->check(CLI::IsMember(enum_names<SurfaceChoice>(kSurfaceChoices)))
      ->capture_default_str();
  cmd->add_option("--crease-angle", args->crease_angle, "dihedral angle in degrees above which an edge stays sharp (--surface smooth)")
      ->capture_default_str();
  cmd->add_option("--sign", args->sign, "auto: flood fill for closed meshes, winding number for open ones")
      ->check(CLI::IsMember(enum_names<SignSource>(kSignSources)))
      ->capture_default_str();
  cmd->add_option("--epsilon", args->epsilon, "boundary-layer width epsilon, world units; default 3 voxels");
  cmd->add_option("--layer-kernel", args->kernel, "boundary-layer kernel")
      ->check(CLI::IsMember(enum_names<LayerKernel>(kLayerKernels)))
      ->capture_default_str();
  cmd->add_option("--sigma", args->sigma, "support of the constant layer kernel, in units of epsilon")->capture_default_str();
  cmd->add_option("--phase", args->phase, "phase field: clamp = clamp(-s/eps,0,1), tanh = (1 - tanh(3s/eps))/2")
      ->check(CLI::IsMember(enum_names<PhaseField>(kPhaseFields)))
      ->capture_default_str();
  cmd->add_option("--fields", args->fields,
                  "fields to write, comma-separated: sdf normal closest layer phase region curvature "
                  "(default: sdf,normal,layer,phase, and region with --backend exact)")
      ->delimiter(',');
  cmd->add_option("--out", args->out,
                  "output file: .vti (ParaView image of the box), .vtp (ParaView points of the band only) or .vdb (OpenVDB sparse grids)");
  cmd->add_option("--report", args->report, "write the JSON report here (default: print it to stdout)");
  cmd->add_option("--threads", args->threads, "worker threads (default: all cores); results do not depend on it")
      ->check(CLI::Range(0, 4096));
  cmd->add_flag("--no-curvature", args->no_curvature, "skip the curvature Jacobian of the area identity");
  cmd->add_flag("--no-self-intersections", args->no_self_intersections, "skip the self-intersection test of the mesh check");
  cmd->add_flag("--repair", args->repair,
                "repair the mesh first (remove degenerate faces, stitch, orient outward), as nlgeo check --repair");
  cmd->add_flag("--quiet", args->quiet, "print nothing but errors");
  return [args] { return run_sdf_command(*args); };
}

}  // namespace nlgeo::app
