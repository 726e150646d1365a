#include "apps/common/solve_job.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <map>
#include <memory>
#include <optional>
#include <sstream>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/band_field.hpp>
#include <nlgeo/geometry/boundary_layer.hpp>
#include <nlgeo/geometry/curvature.hpp>
#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/mesh_check.hpp>
#include <nlgeo/geometry/mesh_faces.hpp>
#include <nlgeo/geometry/mesh_io.hpp>
#include <nlgeo/geometry/mesh_preparation.hpp>
#include <nlgeo/geometry/smooth_normals.hpp>
#include <nlgeo/geometry/smooth_surface.hpp>
#include <nlgeo/geometry/surface_domain.hpp>
#include <nlgeo/geometry/vdb_band.hpp>
#include <nlgeo/geometry/vtk_writer.hpp>
#include <nlgeo/geometry/winding_number.hpp>
#include <nlgeo/nonlocal/distributed.hpp>
#include <nlgeo/nonlocal/problem.hpp>
#include <nlgeo/nonlocal/solver.hpp>

#include "apps/common/domain_checks.hpp"
#include "apps/common/expression.hpp"
#include "apps/common/geometry_warnings.hpp"
#include "apps/common/grid_fields.hpp"
#include "apps/common/json_report.hpp"
#include "apps/common/output_staging.hpp"
#include "apps/common/planner.hpp"
#include "apps/common/scene_data.hpp"

namespace nlgeo::app {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// The cut pairs whose row this rank owns.
std::size_t owned_cut_pairs(const System& sys) {
  const auto [first, last] = sys.owned();
  return static_cast<std::size_t>(std::count_if(sys.cut_pairs.begin(), sys.cut_pairs.end(), [&](const CutPair& c) {
    return static_cast<std::size_t>(c.row) >= first && static_cast<std::size_t>(c.row) < last;
  }));
}

// ---------------------------------------------------------------------------------------------
// Stage bookkeeping for report.json: planned stages, filled in as they run.
class StageLog {
 public:
  explicit StageLog(const Plan& plan) { reset(plan); }
  void reset(const Plan& plan) {
    for (const PlannedStage& s : plan.stages) {
      json& e = entry(s.stage);
      if (e.contains("seconds") && e["status"] == "run") continue;  // already ran (before the plan was refined)
      e = {{"stage", s.name}, {"status", s.run ? "run" : "skipped"}, {"reason", s.reason}, {"seconds", 0.0}};
    }
  }
  json& entry(Stage stage) {
    for (auto& [s, e] : entries_)
      if (s == stage) return e;
    entries_.emplace_back(stage, json::object());
    return entries_.back().second;
  }
  void ran(Stage stage, double seconds, const json& counts = json::object()) {
    json& e = entry(stage);
    e["status"] = "run";
    e["seconds"] = e.value("seconds", 0.0) + seconds;
    for (auto it = counts.begin(); it != counts.end(); ++it) e[it.key()] = it.value();
  }
  /// A distributed run: every stage's seconds the slowest rank's (`max` a collective maximum;
  /// every rank holds the same stages, in the same order).
  void slowest(const std::function<double(double)>& max) {
    for (auto& [stage, e] : entries_)
      if (e.contains("seconds")) e["seconds"] = max(e["seconds"].get<double>());
  }
  json to_json() const {
    json a = json::array();
    for (Stage stage : all_stages())
      for (const auto& [s, e] : entries_)
        if (s == stage) a.push_back(e);
    return a;
  }

 private:
  std::vector<std::pair<Stage, json>> entries_;
};

/// The writer's output directory, staged and locked; none for the other ranks of an MPI run.
std::optional<OutputStaging> stage_outputs(bool writer, const fs::path& dir, const std::vector<fs::path>& inputs) {
  if (!writer) return std::nullopt;
  return std::optional<OutputStaging>(std::in_place, dir, inputs);
}

// ---------------------------------------------------------------------------------------------
// One run of a scene: the state today's stages share, and each stage as a member function, called
// in pipeline order by run_solve.
class SolveRun {
 public:
  SolveRun(const Scene& scene, const fs::path& out_dir, Progress& progress)
      : scene_(scene),
        geo_(scene.geometry),
        disc_(scene.spec),
        h_(disc_.spacing),
        out_dir_(out_dir),
        progress_(progress),
        mpi_(MpiSession::current()),
        writer_(mpi_ == nullptr || mpi_->rank() == 0),
        staging_(stage_outputs(writer_, out_dir, {scene.file, scene.geometry.mesh})),
        plan_(make_plan(scene)),
        log_(plan_) {
    report_["nlgeo"] = "0.1.0";
    report_["scene"] = scene.file.string();
    report_["parameters"] = json::parse(scene.resolved_json);
  }

  const Plan& plan() const { return plan_; }
  /// Whether this process writes the outputs: every run but the ranks after 0 of an MPI run,
  /// which stop after the solve (each rank holds the whole solution), or of a distributed one
  /// after writing their pieces of the fields.
  bool writer() const { return writer_; }
  /// Whether this run's system is built distributed (docs/design.md section 10): every rank
  /// then takes part in every stage up to the output.
  bool distributed() const { return ranks_ != nullptr; }
  void echo_options();
  void compile_region_rules();
  void prepare_mesh_geometry();
  void prepare_shape_geometry();
  SolveResult write_geometry_fields();
  void compile_problem();
  void check_data();
  void build_the_system();
  void report_defects();
  SolveResult write_system_fields();
  void solve_steady_state();
  void step_in_time();
  void diagnose();
  void measure_errors();
  SolveResult write_solution();
  /// The points and the solution, moved out at the very end of a run that solved.
  SolveFields take_fields() { return {std::move(sys_->points.nodes), std::move(u_), t_final_}; }

 private:
  void warn(const std::string& text) {
    warnings_.push_back(text);
    progress_.line("nlgeo: warning: " + text);
  }
  int region_id(const std::string& name);
  void load_and_prepare_mesh();
  void apply_region_rules();
  void build_band();
  void build_smooth_surface();
  void build_band_field();
  void check_feature_size();
  ThinFeature feature_in_slabs(double below, FeatureSide side) const;
  void cut_band_into_slabs(DistanceBandOptions& band);
  void log_system(const System& sys);
  /// The run refused before it allocates when this machine cannot hold it (a part of `volume`
  /// whose mesh band covers `area`).
  void refuse_beyond_memory_of(double volume, double area) const;
  /// Whether this run's system will be built distributed (build_the_system says when).
  bool builds_distributed(int dimension) const;
  void build_static_arrays();
  std::vector<DenseArray> frame_arrays(const std::vector<double>& state, double t, double shift) const;
  SolveResult finish();
  /// The mesh: ours until the band stage moves it into the surface domain.
  const TriangleMesh& mesh() const { return surface_ ? surface_->mesh() : mesh_; }
  const DistanceBand& band() const { return surface_->band(); }

  // The scene and where the run writes.
  const Scene& scene_;
  const SceneGeometry& geo_;
  const ProblemSpec& disc_;
  const double h_;
  const fs::path out_dir_;
  Progress& progress_;
  /// Where the writer stages a file.
  std::function<fs::path(const std::string&)> stage() {
    return [this](const std::string& name) { return staging_ ? staging_->path(name) : piece_dir_ / name; };
  }
  /// A whole-system count from this rank's share (the value itself but in a distributed run).
  double total(double mine) const { return ranks_ ? mpi_->sum(mine) : mine; }
  /// A distributed run: every rank's pieces are in the staging directory before rank 0 goes on,
  /// and the stages so far report the slowest rank's seconds.
  void wait_for_pieces() {
    if (!ranks_) return;
    ranks_->barrier();
    log_.slowest([this](double s) { return mpi_->max(s); });
  }
  MpiSession* const mpi_;  // the MPI run this process is a rank of, or nullptr
  const bool writer_;
  std::optional<OutputStaging> staging_;     // the writer's
  std::shared_ptr<const Collective> ranks_;  // a distributed build's ranks, or null
  fs::path piece_dir_;                       // a distributed build: the writer's staging directory
  std::vector<double> z_cuts_;               // a distributed mesh run: its slabs in world z
  const Clock::time_point start_ = Clock::now();
  Plan plan_;
  StageLog log_;
  json report_, warnings_ = json::array();
  // Geometry: a mesh with its band, or an analytic shape; regions from groups and rules.
  TriangleMesh mesh_;
  MeshReport mesh_report_;
  std::unique_ptr<AnalyticShape> shape_;
  std::vector<std::string> region_names_;
  std::vector<std::unique_ptr<Expression>> rules_;
  std::vector<std::pair<int, const Expression*>> rule_ids_;
  std::vector<const SceneBoundary*> entry_of_;  // boundary entry of each region id (with a system)
  std::unique_ptr<SurfaceDomain> surface_;      // the mesh (moved in), its band, surface and field
  std::unique_ptr<RegionRuleField> shape_rules_;
  const DistanceField* field_ = nullptr;
  Domain domain_;
  // The problem, its system and its solution.
  CompiledData data_;
  ProblemSpec spec_;
  std::vector<VolumeData> volume_data_;
  std::shared_ptr<Expression> initial_, exact_solution_;
  std::optional<System> sys_;
  std::vector<DenseArray> static_arrays_;
  std::vector<double> u_;
  double t_final_ = 0.0, neumann_c_ = 0.0, shift_ = 0.0;
  json solver_;
  std::vector<std::pair<double, std::string>> frames_;
  std::string flux_line_;  // printed after the errors
};

// The end of every run: stages and warnings into the report, the report written last, the staged
// files moved into place.
SolveResult SolveRun::finish() {
  report_["stages"] = log_.to_json();
  report_["warnings"] = warnings_;
  report_["seconds"] = seconds_since(start_);
  write_json_file(staging_->path("report.json"), report_);
  progress_.check("the output");
  staging_->commit("report.json");
  return {report_, staging_->names(), std::nullopt};
}

void SolveRun::echo_options() {
  std::ostringstream echo;
  echo << "nlgeo solve " << scene_.file.string() << ": " << (plan_.mesh ? "mesh " + geo_.mesh.filename().string() : "shape " + geo_.shape)
       << ", h = " << short_number(h_) << ", delta = " << short_number(disc_.horizon) << ", epsilon = " << short_number(disc_.epsilon)
       << ", kernel " << disc_.kernel;
  if (plan_.system)
    echo << ", " << to_string(scene_.spec.formulation) << ", " << to_string(scene_.time.mode)
         << (plan_.transient ? " (" + to_string(scene_.stepping.scheme) + ", t_end = " + short_number(scene_.stepping.t_end) + ")" : "");
  echo << " -> " << out_dir_.string();
  progress_.line(echo.str());
  std::string skipped;
  for (const PlannedStage& st : plan_.stages)
    if (!st.run) skipped += (skipped.empty() ? "" : ", ") + st.name;
  progress_.line("  skipping: " + (skipped.empty() ? std::string("nothing") : skipped));
}

void SolveRun::compile_region_rules() {
  for (const SceneRegionRule& r : geo_.regions) {
    try {
      rules_.push_back(std::make_unique<Expression>(r.where.text, region_variables()));
    } catch (const ParameterError& e) {
      throw SceneError(r.where.where + ": " + r.where.key + ": " + e.what());
    }
  }
}

int SolveRun::region_id(const std::string& name) {
  auto it = std::find(region_names_.begin(), region_names_.end(), name);
  if (it != region_names_.end()) return static_cast<int>(it - region_names_.begin());
  region_names_.push_back(name);
  return static_cast<int>(region_names_.size() - 1);
}

// --- Geometry from a mesh: load, prepare, regions, band, the field the system reads. ------------
void SolveRun::prepare_mesh_geometry() {
  load_and_prepare_mesh();
  apply_region_rules();
  if (plan_.system) {
    std::vector<bool> used(region_names_.size(), false);
    for (int r : mesh_.triangle_region) used[static_cast<std::size_t>(r)] = true;
    entry_of_ = match_boundary_entries(scene_, region_names_, used);
  }
  build_band();
  build_smooth_surface();
  build_band_field();
  if (plan_.system && !builds_distributed(3)) check_feature_size();  // a distributed band's: after the ranks meet
  domain_.field = field_;
  report_["regions"] = region_names_;
}

void SolveRun::load_and_prepare_mesh() {
  progress_.begin("mesh");
  auto t0 = Clock::now();
  mesh_ = load_mesh(geo_.mesh, MeshLoadOptions{.scale = geo_.scale, .translate = geo_.translate, .weld = true});
  log_.ran(Stage::mesh_load, seconds_since(t0), {{"triangles", mesh_.triangles.size()}, {"vertices", mesh_.vertices.size()}});
  progress_.check("the mesh check");
  t0 = Clock::now();
  PreparedMesh prepared =
      prepare_mesh(std::move(mesh_), geo_.mesh.string(), MeshPreparationOptions{.repair = geo_.repair, .fill_holes = geo_.fill_holes});
  mesh_ = std::move(prepared.mesh);
  mesh_report_ = std::move(prepared.check);
  log_.ran(Stage::mesh_check, seconds_since(t0),
           {{"defect_triangles", mesh_report_.defect_triangles.size()}, {"preparation", to_json(prepared.log)}});
  report_["mesh"] = to_json(mesh_report_);
  report_["mesh"]["preparation"] = to_json(prepared.log);
  report_["mesh"]["repairs"] = to_json(prepared.log);  // orientation always, the rest with geometry.repair
  const std::int64_t buried = prepared.log.buried_triangles_removed;
  if (buried > 0) report_["mesh"]["buried_triangles_removed"] = buried;
  for (const std::string& change : prepared.changes) warn(change);
  progress_.end(std::to_string(mesh_.triangles.size()) + " triangles" + (mesh_report_.closed ? ", closed" : ", open") +
                (buried > 0 ? ", " + std::to_string(buried) + " buried in overlaps removed" : std::string()));
  plan_ = make_plan(scene_, &mesh_report_);
  log_.reset(plan_);
  region_names_ = mesh_.region_names;
}

void SolveRun::apply_region_rules() {
  if (rules_.empty()) return;
  const auto t0 = Clock::now();
  std::vector<TriangleRegionRule> rules;
  for (std::size_t k = 0; k < rules_.size(); ++k) {
    const Expression* rule = rules_[k].get();
    rules.push_back({region_id(geo_.regions[k].name), [rule](const Vec3& c, const Vec3& n) {
                       return (*rule)({c[0], c[1], c[2], n[0], n[1], n[2]}) != 0.0;
                     }});
  }
  mesh_.region_names = region_names_;
  const std::vector<std::int64_t> count = nlgeo::apply_region_rules(mesh_, rules);
  json counts = json::object();
  for (std::size_t r = 0; r < region_names_.size(); ++r) counts[region_names_[r]] = count[r];
  log_.ran(Stage::region_rules, seconds_since(t0), {{"triangles_per_region", counts}});
}

void SolveRun::build_band() {
  refuse_beyond_memory_of(std::abs(signed_volume(mesh_)), surface_area(mesh_));
  progress_.begin("signed distance");
  const auto t0 = Clock::now();
  SurfaceDomainOptions options{.band = {.voxel = h_,
                                        .half_width = plan_.band_half_width,
                                        .backend = geo_.backend,
                                        .sign = geo_.sign,
                                        .closest_points = plan_.closest_points},
                               .surface = geo_.surface,
                               .normals = geo_.normals,
                               .crease_angle = geo_.crease_angle,
                               .exact_queries = true};
  if (builds_distributed(3)) cut_band_into_slabs(options.band);
  surface_ = std::make_unique<SurfaceDomain>(std::move(mesh_), options);
  surface_->build_band(progress_.hook());
  const DistanceBand& built = band();
  json counts = {{"band_nodes", built.active.size()},  // a distributed band: rank 0's z-range
                 {"half_width", plan_.band_half_width},
                 {"sign_method", band().sign_method},
                 {"substages", to_json(built.stages)}};
  if (built.sign_method == "winding-number") counts["ambiguous_sign_nodes"] = built.ambiguous_sign_nodes;
  log_.ran(Stage::signed_distance, seconds_since(t0), counts);
  if (plan_.closest_points)
    log_.ran(Stage::closest_points, 0.0, {{"note", "computed with the distances (same tree query); seconds included in signed-distance"}});
  progress_.end(std::to_string(built.active.size()) + " band nodes, sign by " + built.sign_method);
  progress_.check("the signed distance");
}

// A distributed build: the slabs are cut on OpenVDB's band from its inside test (the same cuts on
// every rank, no communication), and each rank keeps the band nodes of its slab and a reach of
// the horizon and the layer around it; only those get exact distances.
void SolveRun::cut_band_into_slabs(DistanceBandOptions& band) {
  band.z_range = [this](const UniformGrid& grid, const std::function<bool(const Vec3&)>& inside) {
    z_cuts_ = estimate_z_cuts(grid, inside, mpi_->size());
    const auto r = static_cast<std::size_t>(mpi_->rank());
    const double reach = plan_.band_half_width + disc_.horizon + 3.0 * h_;
    return std::pair{z_cuts_[r] - reach, z_cuts_[r + 1] + reach};
  };
}

void SolveRun::build_smooth_surface() {
  const bool smooth = surface_->smooth();  // geometry.surface: "auto" is smooth where it can be
  report_["surface"] = {{"kind", smooth ? "smooth" : "flat"}, {"asked", to_string(geo_.surface)}};
  if (!smooth) {
    if (geo_.surface == SurfaceChoice::automatic)
      log_.entry(Stage::smooth_surface) = {{"stage", to_string(Stage::smooth_surface)},
                                           {"status", "skipped"},
                                           {"seconds", 0.0},
                                           {"reason",
                                            "geometry.surface = \"auto\": the polyhedron, because the mesh is open or not consistently "
                                            "oriented, backend = \"vdb\", or normals = \"face\""}};
    return;
  }
  progress_.begin("smooth surface");
  const auto t0 = Clock::now();
  surface_->build_smooth_surface();
  const SmoothSurface& surface = *surface_->smooth_surface();
  const json counts = {{"crease_edges", surface.crease_edges()},   {"straightened_triangles", surface.straightened()},
                       {"max_deviation", surface.max_deviation()}, {"area", surface.area()},
                       {"enclosed_volume", surface.volume()},      {"band_nodes", band().active.size()}};
  report_["surface"].update(counts);
  log_.ran(Stage::smooth_surface, seconds_since(t0), counts);
  if (surface.straightened() > 0)
    warn(std::to_string(surface.straightened()) +
         " triangles bend too sharply for a smooth patch and stay flat; refine the mesh "
         "there, or lower geometry.crease_angle to keep those edges sharp");
  progress_.end(std::to_string(surface.crease_edges()) + " crease edges kept sharp, largest bulge " +
                std::to_string(surface.max_deviation()));
  progress_.check("the smooth surface");
}

void SolveRun::build_band_field() {
  // The band with the normals the boundary data read, and with a system the crease patches of
  // the layer near sharp edges (nonlocal/consistent_layer).
  surface_->build_field(plan_.system);
  field_ = &surface_->field();
  domain_.bounds = surface_->band_field().aligned_bounds(mesh_report_.bounds);
  domain_.dimension = 3;
  if (!plan_.curvature) return;
  const auto t0 = Clock::now();
  surface_->build_curvature();
  domain_.principal_curvatures = [this](const Vec3& x) -> std::array<double, 2> {
    const SurfacePoint q = field_->query(x);
    if (q.triangle < 0) return {0.0, 0.0};
    const CurvatureAt c = surface_->curvature(q.triangle, q.closest);
    const double root = std::sqrt(std::max(0.0, c.mean * c.mean - c.gaussian));
    return {c.mean + root, c.mean - root};
  };
  log_.ran(Stage::curvature, seconds_since(t0),
           {{"vertices", mesh().vertices.size()}, {"from", surface_->smooth_surface() ? "smooth-surface" : "mesh-vertices"}});
}

// A distributed band: each rank's own z-range, reduced over the ranks.
ThinFeature SolveRun::feature_in_slabs(double below, FeatureSide side) const {
  if (z_cuts_.empty()) return thinnest_feature(band(), below, side);
  const auto r = static_cast<std::size_t>(mpi_->rank());
  ThinFeature t = thinnest_feature(band(), below, side, {z_cuts_[r], z_cuts_[r + 1]});
  const double thinnest = -mpi_->max(t.nodes > 0 ? -t.half_thickness : -HUGE_VAL);
  const double chosen = -mpi_->max(t.nodes > 0 && t.half_thickness == thinnest ? -static_cast<double>(r) : -HUGE_VAL);
  const bool mine = static_cast<double>(r) == chosen;
  ThinFeature out;
  out.nodes = static_cast<std::int64_t>(mpi_->sum(static_cast<double>(t.nodes)));
  out.inside_nodes = static_cast<std::int64_t>(mpi_->sum(static_cast<double>(t.inside_nodes)));
  if (out.nodes > 0) out.half_thickness = thinnest;
  for (std::size_t k = 0; k < 3; ++k) out.where[k] = mpi_->sum(mine ? t.where[k] : 0.0);
  return out;
}

void SolveRun::check_feature_size() {
  const auto t0 = Clock::now();
  const double widest = std::max(disc_.horizon, disc_.epsilon);
  const ThinFeature thin = feature_in_slabs(std::min(widest, plan_.band_reach), FeatureSide::inside);
  json thin_json = {{"ridge_nodes_below_width", thin.nodes}, {"inside_band_nodes", thin.inside_nodes}};
  if (thin.nodes > 0) {
    thin_json["half_thickness"] = thin.half_thickness;
    thin_json["where"] = {thin.where[0], thin.where[1], thin.where[2]};
  }
  // Walls, not tips: the ridge of a thin wall is a sheet of nodes; a patch 2 max(δ, ε) across has
  // (2 max(δ, ε)/h)² of them. The tip of a horn or cone has a handful: reported, not warned.
  thin_json["warn_above_nodes"] = thin_wall_sheet_nodes(widest, h_);
  const Knobs knobs{.widths = "delta and epsilon",
                    .spacing = "h",
                    .ratio = "discretization.delta = \"kh\"",
                    .measured = "report.json's boundary-layer layer_sum_relative_error (the area every flux misses) and errors.linf_at"};
  const PartSize part{
      .volume = std::abs(signed_volume(mesh())), .area = surface_area(mesh()), .memory = static_cast<double>(available_memory_bytes())};
  if (auto w = thin_wall_warning(thin, widest, h_, "the nonlocal interaction reaches across it there", knobs, part)) warn(*w);
  // Gaps of the outside narrower than δ: points on both sides interact across them.
  const ThinFeature gap = feature_in_slabs(std::min(0.5 * disc_.horizon, plan_.band_reach), FeatureSide::outside);
  thin_json["gap_ridge_nodes_below_horizon"] = gap.nodes;
  if (gap.nodes > 0) {
    thin_json["gap_width"] = 2.0 * gap.half_thickness;
    thin_json["gap_where"] = {gap.where[0], gap.where[1], gap.where[2]};
  }
  // With line of sight the points across such a gap do not interact: the operator stage reports
  // the pairs it cut. Without it, heat crosses the gap, and the run says so.
  if (!disc_.line_of_sight)
    if (auto w = gap_warning(gap, disc_.horizon, h_, {.widths = "delta", .spacing = "h", .ratio = {}, .measured = {}})) warn(*w);
  log_.ran(Stage::feature_size, seconds_since(t0), thin_json);
}

void SolveRun::prepare_shape_geometry() {
  shape_ = make_shape(geo_);
  region_names_ = {"surface"};
  for (std::size_t k = 0; k < rules_.size(); ++k) rule_ids_.emplace_back(region_id(geo_.regions[k].name), rules_[k].get());
  if (!rule_ids_.empty()) {
    shape_rules_ = std::make_unique<RegionRuleField>(*shape_, rule_ids_);
    field_ = shape_rules_.get();
    log_.ran(Stage::region_rules, 0.0, {{"regions", region_names_}});
  } else {
    field_ = shape_.get();
  }
  domain_ = analytic_domain(*shape_);
  refuse_beyond_memory_of(shape_->volume(), 0.0);
  if (plan_.system) entry_of_ = match_boundary_entries(scene_, region_names_, std::vector<bool>(region_names_.size(), true));
  report_["shape"] = {{"name", shape_->name()},
                      {"dimension", shape_->dimension()},
                      {"boundary_measure", shape_->boundary_measure()},
                      {"volume", shape_->volume()}};
  domain_.field = field_;
  report_["regions"] = region_names_;
}

// Lower bounds of what a run holds, measured: at least 300 bytes per point (382–420 from 10⁶
// points up, docs/results.md, "Time per point against points") and 40 per band node (its distance, normal and index); every rank
// of an MPI run on this machine holds the band, and its share of the points when the build is
// distributed (all of them when not).
void SolveRun::refuse_beyond_memory_of(double volume, double area) const {
  constexpr double kPointBytes = 300.0, kBandNodeBytes = 40.0;
  const int d = plan_.mesh ? 3 : shape_->dimension();
  const double cell = std::pow(h_, d);
  const double band_nodes = area * 2.0 * plan_.band_half_width / cell, points = plan_.system ? volume / cell : 0.0;
  double ranks_here = 1.0;
  for (const char* local : {"OMPI_COMM_WORLD_LOCAL_SIZE", "MPI_LOCALNRANKS"})
    if (const char* v = std::getenv(local)) ranks_here = std::max(1.0, std::atof(v));
  const double points_per_rank = builds_distributed(d) ? points / mpi_->size() : points;
  std::string what = short_number(band_nodes) + " band nodes";
  if (points > 0.0) what = (band_nodes > 0.0 ? what + " and " : std::string()) + short_number(points) + " points";
  what += " at h = " + short_number(h_) + (ranks_here > 1.0 ? ", on each of " + short_number(ranks_here) + " ranks here" : "");
  refuse_beyond_memory(ranks_here * (band_nodes * kBandNodeBytes + points_per_rank * kPointBytes), what, "discretization.h");
}

// Geometry-only outputs: fields on the band's box (mesh) or the shape's box.
SolveResult SolveRun::write_geometry_fields() {
  progress_.check("the output");
  const auto t0 = Clock::now();
  // The solver's grid for a shape, covering its box grown by the layer width.
  const UniformGrid grid = plan_.mesh ? band().active.grid : covering_grid(domain_.bounds, shape_->dimension(), h_, plan_.band_half_width);
  if (grid.node_count() > 400'000'000)
    throw ParameterError("the output grid would have " + std::to_string(grid.node_count()) + " nodes; use a larger h");
  write_vti(staging_->path("geometry.vti"), grid, geometry_arrays(scene_, *field_, grid, true));
  const json out = {{"files", {"geometry.vti"}}, {"grid_nodes", grid.node_count()}};
  report_["outputs"] = out;
  log_.ran(Stage::output, seconds_since(t0), out);
  return finish();
}

// --- The problem: options, data, boundary conditions. -----------------------------------------
void SolveRun::compile_problem() {
  const SceneProblem& problem = scene_.problem;
  spec_ = problem_spec(scene_);  // the options, as the planner read them; the data follow
  if (problem.kappa.given()) {
    auto k = data_.add(problem.kappa, volume_variables());
    volume_data_.push_back({&problem.kappa, k.get(), true});
    if (!k->is_constant() || (*k)({0.0, 0.0, 0.0, 0.0}) != 1.0) spec_.kappa = [k](const Vec3& x) { return (*k)({x[0], x[1], x[2], 0.0}); };
  }
  if (problem.source.given()) {
    auto f = data_.add(problem.source, volume_variables());
    volume_data_.push_back({&problem.source, f.get(), false});
    spec_.source = [f](const Vec3& x, double t) { return (*f)({x[0], x[1], x[2], t}); };
  }
  if (scene_.time.initial.given()) {
    initial_ = data_.add(scene_.time.initial, volume_variables());
    volume_data_.push_back({&scene_.time.initial, initial_.get(), false});
  }
  if (problem.exact.given()) {
    exact_solution_ = data_.add(problem.exact, volume_variables());
    volume_data_.push_back({&problem.exact, exact_solution_.get(), false});
  }
  // One condition per region id (entries were matched to regions before the band was built).
  if (plan_.regions) {
    for (std::size_t r = 0; r < region_names_.size(); ++r) spec_.boundary.push_back(make_condition(*entry_of_[r], data_));
  } else {
    spec_.boundary.push_back(make_condition(problem.boundary.front(), data_));
  }
}

// Bad data somewhere in the domain or on the boundary are found now, not after the operator is
// built; the expressions are the ones the conditions compiled.
void SolveRun::check_data() {
  const auto t0 = Clock::now();
  std::vector<BoundaryData> boundary;
  auto add = [&](const SceneExpression& e, const std::vector<std::string>& vars, bool collar, const SceneBoundary& b) {
    if (e.given()) boundary.push_back({&e, data_.add(e, vars).get(), collar, &b});
  };
  for (const SceneBoundary& b : scene_.problem.boundary) {
    add(b.g, boundary_variables(), false, b);
    add(b.u_inf, surface_variables(), false, b);
    add(b.value, surface_variables(), true, b);
  }
  const UniformGrid grid = covering_grid(domain_.bounds, domain_.dimension, h_, disc_.horizon + h_);
  const DataSites sites{
      .field = field_, .grid = &grid, .delta = disc_.horizon, .entry_of = plan_.regions ? entry_of_ : std::vector<const SceneBoundary*>{}};
  check_scene_data(volume_data_, boundary, sites, 0.0);
  log_.ran(Stage::points, seconds_since(t0), {{"data_checked", volume_data_.size() + boundary.size()}});
}

// --- Points, operator and boundary layer. --------------------------------------------------------
bool SolveRun::builds_distributed(int dimension) const {
  return mpi_ != nullptr && mpi_->size() > 1 && plan_.system && dimension == 3 && scene_.solver.preconditioner != PreconditionerChoice::amg;
}

// An MPI run of P > 1 ranks builds its system distributed (each rank its slab and halo) for a
// 3D domain with a preconditioner built from the ranks' own rows; BoomerAMG on the whole M and
// 1D/2D scenes build the whole system on every rank (docs/design.md section 10).
void SolveRun::build_the_system() {
  progress_.begin("points, operator and boundary layer");
  if (builds_distributed(domain_.dimension)) {
    // A shape's slabs are cut here, from its inside test on the system's lattice, before the
    // ranks meet: a refusal (more ranks than planes) stops every rank cleanly.
    if (z_cuts_.empty())
      z_cuts_ = estimate_z_cuts(
          covering_grid(domain_.bounds, 3, h_, 0.0), [this](const Vec3& x) { return field_->query(x).s < 0.0; }, mpi_->size());
    ranks_ = mpi_->collective();
    piece_dir_ = ranks_->broadcast(writer_ ? staging_->directory().string() : std::string());
  }
  if (plan_.mesh && ranks_) check_feature_size();  // its reductions come after the ranks met
  sys_.emplace(build_system(domain_, spec_, progress_.hook(), ranks_, z_cuts_));
  log_system(*sys_);
  const double cut = total(static_cast<double>(owned_cut_pairs(*sys_))) / 2.0;
  progress_.end(std::to_string(sys_->global_size()) + " points" +
                (ranks_ ? " on " + std::to_string(mpi_->size()) + " ranks" : std::string()) + ", " +
                short_number(total(static_cast<double>(sys_->op->neighbour_count()))) + " neighbour pairs" +
                (cut > 0.0 ? ", " + short_number(cut) + " pairs across the outside cut (line of sight)" : std::string()));
  progress_.check("the operator assembly");
}

void SolveRun::log_system(const System& sys) {
  std::map<std::string, double> sec;
  for (const auto& [name, seconds] : sys.stage_seconds) sec[name] += seconds;
  // Counts over this rank's own points, summed over the ranks (a distributed build).
  const auto [first, last] = sys.owned();
  std::array<double, 5> counts{};  // inside, layer, edge and corner points, face terms
  for (std::size_t a = first; a < last; ++a) {
    counts[0] += sys.inside[a] ? 1 : 0;
    counts[1] += sys.layer[a] != 0.0 ? 1 : 0;
    counts[2] += !sys.location.empty() && sys.location[a] == 2 ? 1 : 0;
    counts[3] += !sys.location.empty() && sys.location[a] == 3 ? 1 : 0;
  }
  for (const FaceTerm& term : sys.face_terms) counts[4] += term.point >= first && term.point < last ? 1 : 0;
  for (double& c : counts) c = total(c);
  const auto count = [&](std::size_t k) { return static_cast<std::int64_t>(counts[k]); };
  json points = {
      {"points", sys.global_size()}, {"inside", count(0)}, {"fixed", sys.fixed_count}, {"grid_nodes", sys.points.nodes.grid.node_count()}};
  if (ranks_) {
    points["ranks"] = mpi_->size();
    points["largest_rank_points"] = mpi_->max(static_cast<double>(last - first));
    points["largest_rank_window"] = mpi_->max(static_cast<double>(sys.size()));  // its slab and halo
  }
  log_.ran(Stage::points, sec["sample geometry"], points);
  // A distributed build's operator rows: every rank's window, halo rows included.
  const double cut_pairs = total(static_cast<double>(owned_cut_pairs(sys))) / 2.0;  // each pair is listed both ways
  log_.ran(Stage::op, sec["operator"] + sec["tangential correction"] + sec["line of sight"],
           {{"cut_pairs", static_cast<std::int64_t>(cut_pairs)},
            {"sight_tests", static_cast<std::int64_t>(total(static_cast<double>(sys.sight_tests)))},
            {"sight_queries", static_cast<std::int64_t>(total(static_cast<double>(sys.sight_queries)))},
            {"line_of_sight", sys.spec.line_of_sight},
            {"nonzeros",
             static_cast<std::int64_t>(total(static_cast<double>(sys.op->neighbour_count() + static_cast<std::int64_t>(sys.size()))))},
            {"stencil_offsets", sys.stencil.offsets.size()},
            {"interior_rows", static_cast<std::int64_t>(total(static_cast<double>(sys.op->interior_rows())))},
            {"storage_bytes", static_cast<std::int64_t>(total(static_cast<double>(sys.op->storage_bytes())))},
            {"tangential_passes", sys.tangential_passes}});
  const double area = plan_.mesh ? surface_area(mesh()) : shape_->boundary_measure();  // after buried faces went
  const std::int64_t layer_points = count(1), edge_points = count(2), corner_points = count(3);
  log_.ran(Stage::boundary_layer, sec["boundary layer"],
           {{"layer_points", layer_points},
            {"layer_sum", sys.layer_sum},
            {"boundary_measure", area},
            {"layer_sum_relative_error", area > 0.0 ? (sys.layer_sum - area) / area : 0.0},
            {"faces", domain_.field->face_count()},
            {"face_terms", count(4)},
            {"edge_points", edge_points},
            {"corner_points", corner_points},
            {"negative_robin_points", sys.negative_layer_points},
            {"negative_robin_weight", sys.negative_layer_weight}});
  // The layer carries the boundary data into the volume: if it does not sum to the surface's area
  // (a wide kernel layer on a curved part without the Jacobian), every flux is off by it.
  const std::string hint = disc_.layer == LayerChoice::kernel
                               ? "Use the default layer (discretization.layer = \"consistent\"), or jacobian = true, or a smaller epsilon"
                               : "Use a smaller h and delta";
  if (!sys.has_value)
    if (auto w = layer_area_warning(sys.layer_sum, area, hint)) warn(*w);
  if (plan_.nonlocal_average) log_.ran(Stage::nonlocal_average, sec["nonlocal averaging"], {{"weights", sys.average_weight.size()}});
}

// Dirty meshes: what is left of the defects after preparation (open and non-manifold edges,
// self-intersections), each named with its count, and how much of the layer lies on their faces.
void SolveRun::report_defects() {
  const MeshReport& m = mesh_report_;
  if (!plan_.mesh || m.defect_triangles.empty()) return;
  const System& sys = *sys_;
  double touched_weight = 0.0, total_weight = 0.0;
  std::size_t touched = 0, layer_points = 0;
  std::vector<char> defect(mesh().triangles.size(), 0);
  for (int t : m.defect_triangles) defect[static_cast<std::size_t>(t)] = 1;
  const auto [first, last] = sys.owned();
  for (std::size_t a = first; a < last; ++a) {
    if (sys.layer[a] == 0.0) continue;
    ++layer_points;
    const double w = sys.points.volume[a] * std::abs(sys.layer[a]);
    total_weight += w;
    const SurfacePoint q = field_->query(sys.points.nodes.position(a));
    if (q.triangle >= 0 && defect[static_cast<std::size_t>(q.triangle)]) {
      ++touched;
      touched_weight += w;
    }
  }
  touched_weight = total(touched_weight);
  total_weight = total(total_weight);
  touched = static_cast<std::size_t>(total(static_cast<double>(touched)));
  layer_points = static_cast<std::size_t>(total(static_cast<double>(layer_points)));
  const double share = total_weight > 0.0 ? touched_weight / total_weight : 0.0;
  json d = {{"defect_triangles", m.defect_triangles.size()},
            {"boundary_edges", m.boundary_edges},
            {"holes", m.holes.size()},
            {"non_manifold_edges", m.non_manifold_edges},
            {"self_intersections", m.self_intersections},
            {"sign_method", band().sign_method},
            {"layer_points_on_defect_faces", touched},
            {"layer_points", layer_points},
            {"boundary_weight_on_defect_faces", share}};
  if (band().sign_method == "winding-number") d["ambiguous_sign_nodes"] = band().ambiguous_sign_nodes;
  report_["defects"] = d;
  std::vector<std::string> kinds;
  if (m.boundary_edges > 0)
    kinds.push_back(std::to_string(m.boundary_edges) + " boundary edges in " + std::to_string(m.holes.size()) +
                    (m.holes.size() == 1 ? " hole" : " holes") + " left open");
  if (m.non_manifold_edges > 0) kinds.push_back(std::to_string(m.non_manifold_edges) + " non-manifold edges");
  if (m.self_intersections > 0) kinds.push_back(std::to_string(m.self_intersections) + " self-intersecting face pairs");
  std::string list;
  for (std::size_t k = 0; k < kinds.size(); ++k) list += (k == 0 ? "" : k + 1 == kinds.size() ? " and " : ", ") + kinds[k];
  warn("the mesh keeps " + list + "; the domain is defined by the " + band().sign_method + " sign. The closest face is one of those " +
       "defects' faces for " + std::to_string(touched) + " of " + std::to_string(layer_points) + " boundary-layer points (" +
       short_number(100.0 * share) + "% of the boundary weight)" +
       (m.boundary_edges > 0 ? "; geometry.fill_holes = \"all\" (or repair = true) fills the holes" : std::string()));
}

// --- Output arrays. --------------------------------------------------------------------------
void SolveRun::build_static_arrays() {
  const System& sys = *sys_;
  const FieldLayout layout = field_layout(scene_, sys);
  static_arrays_ = layout.geometry(scene_, *field_);
  if (wants(scene_, "layer")) static_arrays_.push_back(dense("layer", 1, layout.place(sys.layer), DenseArray::Kind::Float32));
  if (wants(scene_, "kappa")) static_arrays_.push_back(dense("kappa", 1, layout.place(sys.kappa)));
}

// A frame: the static arrays plus the solution (and its error) at time t.
std::vector<DenseArray> SolveRun::frame_arrays(const std::vector<double>& state, double t, double shift) const {
  const System& sys = *sys_;
  const FieldLayout layout = field_layout(scene_, sys);
  std::vector<DenseArray> arrays = static_arrays_;
  if (wants(scene_, "solution")) arrays.push_back(dense("solution", 1, layout.place(state)));
  if (wants(scene_, "error") && exact_solution_ != nullptr) {
    std::vector<double> e(sys.size());
    for (std::size_t a = 0; a < sys.size(); ++a) {
      const Vec3 x = sys.points.nodes.position(a);
      e[a] = state[a] - (*exact_solution_)({x[0], x[1], x[2], t}) - shift;
    }
    arrays.push_back(dense("error", 1, layout.place(e, &sys.inside)));
  }
  return arrays;
}

// Outputs of the system alone (layer, kappa): no solution asked for.
SolveResult SolveRun::write_system_fields() {
  progress_.check("the output");
  const auto t0 = Clock::now();
  build_static_arrays();
  const UniformGrid& grid = sys_->points.nodes.grid;
  const FieldLayout layout = field_layout(scene_, *sys_);
  const std::string file = layout.name("geometry");
  layout.write(stage(), "geometry", static_arrays_);
  wait_for_pieces();
  if (!writer_) return {};
  const json out = {{"files", {file}}, {"grid_nodes", grid.node_count()}, {"points", sys_->global_size()}};
  report_["outputs"] = out;
  report_["points"] = sys_->global_size();
  report_["layer_sum"] = sys_->layer_sum;
  log_.ran(Stage::output, seconds_since(t0), out);
  return finish();
}

// --- Solve. ------------------------------------------------------------------------------------
void SolveRun::solve_steady_state() {
  progress_.begin("steady solve");
  SolverOptions so = scene_.solver;  // as the scene's keys set them
  so.progress = progress_.hook();
  if (mpi_ != nullptr) so.linear_solver = mpi_->slab_solver(*sys_, so.preconditioner);
  const auto t0 = Clock::now();
  Solution sol = solve_steady(*sys_, so, 0.0);
  u_ = std::move(sol.u);
  neumann_c_ = sol.report.neumann_c;
  solver_ = {{"method", sol.report.method},     {"iterations", sol.report.iterations}, {"total_iterations", sol.report.total_iterations},
             {"residual", sol.report.residual}, {"converged", sol.report.converged},   {"outer_iterations", sol.report.outer_iterations},
             {"tolerance", so.tolerance}};
  if (mpi_ != nullptr) {
    solver_["ranks"] = mpi_->size();
    solver_["build"] = ranks_ ? "distributed" : "replicated";
    solver_["halo_bytes_per_product"] = mpi_->max(so.linear_solver->halo_bytes());  // the largest rank's
  }
  log_.ran(Stage::steady_solve, seconds_since(t0),
           {{"iterations", sol.report.total_iterations}, {"residual", sol.report.residual}, {"setup_seconds", sol.report.setup_seconds}});
  progress_.end(std::to_string(sol.report.total_iterations) + " CG iterations, residual " + short_number(sol.report.residual));
  progress_.check("the diagnostics");
  report_["solver"] = solver_;
}

void SolveRun::step_in_time() {
  const System& sys = *sys_;
  const SceneTime& time = scene_.time;
  TransientOptions to = scene_.stepping;  // as the scene's keys set them
  to.output_every = time.output_every > 0 ? time.output_every : std::numeric_limits<int>::max();
  to.linear = scene_.solver;
  if (mpi_ != nullptr) to.linear.linear_solver = mpi_->slab_solver(sys, to.linear.preconditioner);
  u_.assign(sys.size(), 0.0);
  if (initial_)
    for (std::size_t a = 0; a < sys.size(); ++a) {
      const Vec3 x = sys.points.nodes.position(a);
      u_[a] = (*initial_)({x[0], x[1], x[2], 0.0});
    }
  const auto t0 = Clock::now();
  build_static_arrays();
  const FieldLayout layout = field_layout(scene_, sys);
  to.limits = explicit_dt_limits(sys, u_, to.t_start);  // once: the frame count and the solver read them
  const double dt = to.dt > 0.0 ? to.dt : 0.9 * to.limits->estimate;
  if (writer_)
    refuse_frames_beyond_disk(sys, layout.points, dt, to.t_end, time.output_every, static_arrays_, wants(scene_, "solution"),
                              wants(scene_, "error") && exact_solution_ != nullptr, staging_->available_bytes(), out_dir_);
  double frame_seconds = 0.0;
  to.observer = [&](long, double t, const std::vector<double>& state) {
    if (!writer_ && !ranks_) return;  // a distributed run's ranks write their pieces
    const auto f0 = Clock::now();
    char stem[64];
    std::snprintf(stem, sizeof stem, "solution_%06d", static_cast<int>(frames_.size()));
    const std::string name = layout.name(stem);
    layout.write(stage(), stem, frame_arrays(state, t, 0.0));
    frames_.emplace_back(t, name);
    frame_seconds += seconds_since(f0);
  };
  to.progress = progress_.hook();
  progress_.begin("time stepping");
  const TransientReport tr = solve_transient(sys, u_, to);
  t_final_ = tr.t;
  neumann_c_ = tr.neumann_c;
  solver_ = {{"scheme", to_string(to.scheme)},
             {"steps", tr.steps},
             {"t", tr.t},
             {"dt", tr.dt},
             {"dt_limit", tr.dt_limit},
             {"dt_limit_gershgorin", tr.dt_limit_gershgorin},
             {"linear_iterations", tr.linear_iterations},
             {"reached_steady", tr.reached_steady}};
  if (mpi_ != nullptr) {
    solver_["ranks"] = mpi_->size();
    solver_["build"] = ranks_ ? "distributed" : "replicated";
  }
  report_["mass"] = {{"initial", tr.mass_initial}, {"final", tr.mass_final}, {"change", tr.mass_final - tr.mass_initial}};
  log_.ran(Stage::time_stepping, seconds_since(t0) - frame_seconds, {{"steps", tr.steps}, {"dt", tr.dt}, {"dt_limit", tr.dt_limit}});
  if (writer_) write_pvd(staging_->path("solution.pvd"), frames_);
  log_.ran(Stage::time_series, frame_seconds, {{"frames", frames_.size()}, {"file", "solution.pvd"}});
  progress_.end(std::to_string(tr.steps) + " steps of dt = " + short_number(tr.dt) + " to t = " + short_number(tr.t) + ", " +
                std::to_string(frames_.size()) + " frames");
  progress_.check("the diagnostics");
  report_["solver"] = solver_;
}

// --- Diagnostics: mass, flux per boundary entry, balance. ------------------------------------
void SolveRun::diagnose() {
  const System& sys = *sys_;
  const auto t0 = Clock::now();
  const Diagnostics dg = nlgeo::diagnose(sys, u_, t_final_, neumann_c_);
  auto entry_name = [](const SceneBoundary* b) { return b == nullptr ? std::string("*") : b->region; };
  std::map<std::string, double> per_entry;
  for (const SceneBoundary& b : scene_.problem.boundary) per_entry[b.region] = 0.0;
  auto entry_of = [&](std::size_t r) { return entry_name(r < entry_of_.size() ? entry_of_[r] : entry_of_.back()); };
  for (std::size_t r = 0; r < dg.region_flux.size(); ++r) per_entry[entry_of(r)] += dg.region_flux[r];
  for (std::size_t r = 0; r < dg.collar_flux.size(); ++r)
    if (dg.collar_flux[r] != 0.0) per_entry[entry_of(r)] += dg.collar_flux[r];
  json flux = json::object();
  for (const auto& [name, q] : per_entry) flux[name] = q;
  const double balance = dg.balance;
  json balance_json = {{"sources", dg.source_total},
                       {"boundary_fluxes", dg.balance - dg.source_total - dg.correction_total},
                       {"correction", dg.correction_total},
                       {"net", balance}};
  // Against the gross exchange (every term's magnitude), not the net fluxes: where fluxes cancel
  // (into one face, out of another) their sum is round-off and no scale.
  balance_json["gross"] = dg.gross;
  if (!plan_.transient) balance_json["relative"] = dg.gross > 0.0 ? balance / dg.gross : 0.0;
  if (sys.pure_neumann && !plan_.transient) {
    balance_json["note"] = "pure Neumann: sources + fluxes = c * sum(V zeta) = " + short_number(neumann_c_ * sys.layer_sum) +
                           "; the correction of eq. (22b) removes it, so the net balance is zero up to c";
  } else if (!plan_.transient) {
    balance_json["note"] = "steady: sources + boundary fluxes = 0 up to the solver tolerance";
  } else {
    balance_json["note"] = "transient: net = d(mass)/dt at the final time";
  }
  report_["flux"] = flux;
  report_["balance"] = balance_json;
  report_["neumann_c"] = neumann_c_;
  report_["layer_sum"] = sys.layer_sum;
  if (!report_.contains("mass")) report_["mass"] = {{"final", dg.mass}};
  report_["points"] = sys.global_size();
  log_.ran(Stage::diagnostics, seconds_since(t0), {{"regions", per_entry.size()}});
  std::ostringstream line;
  line << "  flux into the domain:";
  for (const auto& [name, q] : per_entry) line << " " << name << " " << short_number(q) << ";";
  line << " sources " << short_number(dg.source_total) << "; balance " << short_number(balance);
  flux_line_ = line.str();
}

void SolveRun::measure_errors() {
  if (exact_solution_ != nullptr) {
    const auto t0 = Clock::now();
    const auto exact_at = [this](const Vec3& x) { return (*exact_solution_)({x[0], x[1], x[2], t_final_}); };
    // Pure Neumann data fix u only up to a constant (for a transient run, the one its initial mass
    // sets): compare modulo the constant that makes the means agree (docs/design.md section 2, item 3).
    if (sys_->pure_neumann) shift_ = mean_difference(*sys_, u_, exact_at);
    const ErrorNorms e = error_norms(*sys_, u_, exact_at, shift_);
    const std::string note =
        "volume-weighted over the points inside the domain" +
        std::string(
            sys_->pure_neumann ? "; pure Neumann data fix u up to a constant: errors are modulo the shift that makes the means agree" : "");
    report_["errors"] = {
        {"l1", e.l1},      {"l2", e.l2},         {"linf", e.linf}, {"l2_relative", e.l2_relative}, {"exact_l2", e.exact_l2},
        {"shift", shift_}, {"points", e.points}, {"note", note}};
    // Where the error lives: no Γ within δ, one face, an edge, a corner (faces are known for shapes).
    const ErrorByLocation where = error_by_location(*sys_, u_, exact_at, shift_);
    nlohmann::json by_location = nlohmann::json::object();
    for (int c = 0; c < 4; ++c) {
      const auto k = static_cast<std::size_t>(c);
      if (where.points[k] > 0)
        by_location[location_name(c)] = {{"points", where.points[k]}, {"rms", where.rms[k]}, {"share_of_l2_squared", where.share[k]}};
    }
    report_["errors"]["by_location"] = by_location;
    report_["errors"]["linf_at"] = {{"point", {e.linf_at[0], e.linf_at[1], e.linf_at[2]}},
                                    {"location", location_name(e.linf_location)},
                                    {"depth", e.linf_depth},
                                    {"note", "the point of the largest error, its class and its depth below the surface"}};
    log_.ran(Stage::errors, seconds_since(t0), {{"l2", e.l2}});
    progress_.line("  error against problem.exact: L1 " + short_number(e.l1) + ", L2 " + short_number(e.l2) + ", Linf " +
                   short_number(e.linf));
  }
  progress_.line(flux_line_);
}

SolveResult SolveRun::write_solution() {
  progress_.check("the output");
  const auto t0 = Clock::now();
  json files = json::array();
  if (plan_.transient) {
    for (const auto& [t, name] : frames_) files.push_back(name);
    files.push_back("solution.pvd");
  } else {
    build_static_arrays();
    const std::vector<DenseArray> arrays = frame_arrays(u_, t_final_, shift_);
    if (!arrays.empty()) {
      const FieldLayout layout = field_layout(scene_, *sys_);
      layout.write(stage(), "solution", arrays);
      files.push_back(layout.name("solution"));
    }
  }
  wait_for_pieces();
  if (!writer_) return {};
  files.push_back("report.json");
  const UniformGrid& g = sys_->points.nodes.grid;
  const FieldLayout layout = field_layout(scene_, *sys_);
  report_["outputs"] = {
      {"files", files},
      {"grid", {{"origin", {g.origin[0], g.origin[1], g.origin[2]}}, {"spacing", g.spacing}, {"dims", {g.dims[0], g.dims[1], g.dims[2]}}}},
      {"format", layout.name("").substr(1)},
      {"note", layout.points ? "point arrays at the points of the discretisation (VTK PolyData, one vertex each)"
                             : "point arrays on the grid; nodes that are not points of the discretisation hold NaN"}};
  if (!layout.slabs.empty()) report_["outputs"]["pieces"] = layout.slabs.size() - 1;
  if (layout.distributed()) report_["outputs"]["pieces"] = mpi_->size();
  log_.ran(Stage::output, seconds_since(t0), {{"files", files.size()}});
  SolveResult result = finish();
  progress_.line("wrote " + std::to_string(files.size()) + " files to " + out_dir_.string() + " (" + short_number(seconds_since(start_)) +
                 " s)");
  return result;
}

}  // namespace

SolveResult run_solve(const Scene& scene, const fs::path& out_dir, Progress& progress) {
  SolveRun run(scene, out_dir, progress);
  run.echo_options();
  run.compile_region_rules();
  if (run.plan().mesh) {
    run.prepare_mesh_geometry();
  } else {
    run.prepare_shape_geometry();
  }
  if (!run.plan().system) return run.writer() ? run.write_geometry_fields() : SolveResult{};
  run.compile_problem();
  run.check_data();
  run.build_the_system();
  run.report_defects();
  if (!run.plan().solve) return run.writer() || run.distributed() ? run.write_system_fields() : SolveResult{};
  if (run.plan().transient) {
    run.step_in_time();
  } else {
    run.solve_steady_state();
  }
  if (!run.writer() && !run.distributed()) return {};
  run.diagnose();
  run.measure_errors();
  SolveResult result = run.write_solution();
  if (run.writer()) result.fields = run.take_fields();
  return result;
}

}  // namespace nlgeo::app
