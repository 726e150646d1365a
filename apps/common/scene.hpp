// Scene files (TOML, docs/design.md section 5): what `nlgeo solve` reads, validated strictly.
//
// A scene names the geometry (a mesh or an analytic shape, plus region rules), the discretisation,
// the problem (formulation, κ, source, boundary data per region, exact solution), the time mode
// and the outputs. `load_scene` parses it with toml++, applies `--set key=value` overrides, checks
// every key and type, resolves lengths written in units of h ("3h") and compiles every expression
// once to check it; the result is a plain value the planner and the solve job read. Options that
// name a choice hold the libraries' own enums (SignSource, Formulation, TimeScheme, ...), parsed
// from their names once here.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <nlgeo/geometry/boundary_layer.hpp>
#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/hole_filling.hpp>
#include <nlgeo/geometry/surface_domain.hpp>
#include <nlgeo/geometry/vec3.hpp>
#include <nlgeo/nonlocal/problem.hpp>
#include <nlgeo/nonlocal/solver.hpp>

namespace nlgeo::app {

/// A scene that cannot be used. The message reads "FILE:LINE: KEY: problem; fix", where FILE is
/// the scene file (or "--set" for an override) and KEY the dotted key ("problem.boundary[1].g").
class SceneError : public ParameterError {
 public:
  using ParameterError::ParameterError;
};

/// An expression from the scene, with where it came from (for messages raised later, e.g. a value
/// that is not finite at some point).
struct SceneExpression {
  /// muparser text; empty when the key is absent.
  std::string text;
  /// Dotted key and location, e.g. "problem.source" at "scene.toml:12".
  std::string key;
  std::string where;
  bool given() const { return !text.empty(); }
};

/// A region defined by a rule: the triangles (mesh) or closest points (shape) where `where` is
/// non-zero. Rules are applied in order after the mesh's own groups: a later rule wins.
struct SceneRegionRule {
  std::string name;
  /// Over x, y, z (the triangle centroid or closest point) and nx, ny, nz (its outward normal).
  SceneExpression where;
};

/// [geometry]: exactly one of `mesh` and `shape`.
struct SceneGeometry {
  /// Mesh file, resolved relative to the scene file's directory when relative. Empty for shapes.
  std::filesystem::path mesh;
  /// "interval" | "disc" | "ball" | "box" | "cylinder" | "torus"; empty for meshes.
  std::string shape;
  /// Shape parameters, world units: ball/disc/cylinder/torus centre, radius (ball, disc,
  /// cylinder), box and interval corners (interval uses min[0], max[0]), cylinder/torus axis and
  /// half_length, torus major_radius and minor_radius.
  Vec3 center{0.0, 0.0, 0.0};
  double radius = 0.0;
  Vec3 min{0.0, 0.0, 0.0};
  Vec3 max{0.0, 0.0, 0.0};
  Vec3 axis{0.0, 0.0, 1.0};
  double half_length = 0.0;
  double major_radius = 0.0;
  double minor_radius = 0.0;
  /// Mesh only: file coordinates × scale + translate; repair as `nlgeo check --repair`; the sign
  /// ("auto" | "vdb" | "winding") and the distance backend ("exact" | "vdb").
  double scale = 1.0;
  Vec3 translate{0.0, 0.0, 0.0};
  bool repair = false;
  /// Mesh only: which holes of an open mesh are filled before the solve ("small", "all", "none").
  HoleFilling fill_holes = HoleFilling::small;
  SignSource sign = SignSource::automatic;
  DistanceBackend backend = DistanceBackend::exact;
  /// Mesh only: what the mesh stands for. "smooth": a curved surface through its vertices
  /// (geometry/smooth_surface; creases above `crease_angle` stay sharp, planar faces stay flat)
  /// that gives s, n, p and curvature; "flat": the polyhedron itself; "auto" (default): smooth
  /// for a closed, consistently oriented mesh read with the exact backend and normals = "smooth",
  /// flat otherwise.
  SurfaceChoice surface = SurfaceChoice::automatic;
  /// Mesh only, flat surface: the normal boundary data read at the closest point: "smooth" (per-corner normals
  /// interpolated across each triangle; edges sharper than `crease_angle` degrees stay sharp) or
  /// "face" (∇s: the facet's own normal wherever the closest point lies inside a facet, which
  /// makes a manufactured solution exact for the polyhedron but carries the facets' jumps into
  /// the data).
  NormalChoice normals = NormalChoice::smooth;
  double crease_angle = 30.0;
  /// [[geometry.region]] tables, in file order.
  std::vector<SceneRegionRule> regions;
};

/// One [[problem.boundary]] table.
struct SceneBoundary {
  /// "*" (every region not named by another entry), a mesh group name or a rule name.
  std::string region = "*";
  /// flux, robin or value (a flux whose g reads u is made nonlinear by the solve job).
  BoundaryKind type = BoundaryKind::flux;
  /// flux: g over x, y, z, nx, ny, nz, t, u (evaluated at the closest boundary point p with its
  /// outward normal); a g that reads u is nonlinear (Newton), its derivative `dg_du` (same
  /// variables) optional — a central difference is used without it.
  SceneExpression g;
  SceneExpression dg_du;
  /// robin: κ ∂u/∂n = −α (u − u_inf), α > 0 a number, u_inf over x, y, z, nx, ny, nz, t at the
  /// closest boundary point and its outward normal (default "0").
  double alpha = 0.0;
  SceneExpression u_inf;
  /// value: u = value over x, y, z, nx, ny, nz, t on the collar outside this region (x the collar
  /// point, n the normal of its closest boundary point).
  SceneExpression value;
  /// "scene.toml:23" of the table, for messages about the region name.
  std::string where;
};

/// [problem]'s data; absent for a geometry-only scene (e.g. output.fields = ["sdf"]). Its options
/// (formulation, the Neumann correction, the solver's) are read into Scene::spec and Scene::solver.
struct SceneProblem {
  /// κ over x, y, z (default 1); source f over x, y, z, t (default 0); exact u* over x, y, z, t.
  SceneExpression kappa;
  SceneExpression source;
  SceneExpression exact;
  std::vector<SceneBoundary> boundary;
};

/// Whether a scene solves for the steady state or steps in time.
enum class TimeMode { steady, transient };
/// "steady" | "transient".
std::string to_string(TimeMode mode);

/// [time]'s keys that are not TransientOptions (those are read into Scene::stepping).
struct SceneTime {
  TimeMode mode = TimeMode::steady;
  /// Write a frame every this many steps (and the first and last); 0: first and last only.
  int output_every = 0;
  /// Initial state over x, y, z (default 0).
  SceneExpression initial;
};

/// [output].
struct SceneOutput {
  /// Output directory; default "out/<scene file stem>"; `--out` overrides it.
  std::filesystem::path dir;
  /// Any of "sdf", "normal", "closest", "region", "layer", "phase", "kappa", "solution", "error".
  /// Default ["solution"] with a [problem], ["sdf"] without.
  std::vector<std::string> fields;
  /// "auto", "vti" (the grid's box, NaN off the points) or "vtp" (the points only). auto: vtp
  /// when the box has more than kDenseOutputNodes nodes and more than 4 per point, else vti.
  std::string format = "auto";
};

/// Boxes up to 2^21 nodes (16 MB per Float64 field) are written dense by output.format = "auto"
/// whatever their shape; a larger box with more than 4 nodes per point (a dense file mostly NaN)
/// is written as the points (.vtp), whose size follows the points.
inline constexpr std::int64_t kDenseOutputNodes = std::int64_t{1} << 21;

struct Scene {
  /// The scene file as given.
  std::filesystem::path file;
  SceneGeometry geometry;
  /// The libraries' own options, written by the key tables straight into them: [discretization]
  /// (spacing = h, horizon = δ, epsilon, mu in world units, resolved from "k h" forms) and
  /// [problem]'s formulation and neumann_correction in `spec` (its data functions stay empty: the
  /// solve job compiles them from `problem`); [problem]'s solver keys in `solver`; [time]'s
  /// stepping keys in `stepping`.
  ProblemSpec spec;
  SolverOptions solver;
  TransientOptions stepping;
  bool has_problem = false;
  SceneProblem problem;
  SceneTime time;
  SceneOutput output;
  /// Every key after overrides and defaults, as JSON text (a TOML document rendered as JSON), for
  /// the report's "parameters" and the echo at start.
  std::string resolved_json;
};

/// Field names `output.fields` accepts.
/// One key of a scene, as the reference documents it.
struct SceneKey {
  /// "geometry", "geometry.region", "discretization", "problem", "problem.boundary", "time", "output".
  std::string table;
  std::string key;
  /// The default as the reference shows it ("\"3h\"", "true", "required"; empty when none).
  std::string fallback;
  std::string meaning;
};

/// Every key a scene accepts, table by table in reference order. The key tables in
/// apps/common/scene.cpp are the one place a key is spelled: the reader, resolved_json, the unknown-key
/// messages, the scene reference (docs/scenes.md) and `nlgeo solve --help` all come from them.
const std::vector<SceneKey>& scene_keys();

/// The scene reference as a Markdown table: docs/scenes.md's key table is this text
/// (test_scene checks it; NLGEO_UPDATE_DOCS=1 build/tests/test_scene rewrites it).
std::string scene_reference_markdown();

/// One line per table, "[discretization] h, delta, ...": the keys for `nlgeo solve --help`.
std::string scene_keys_summary();

const std::vector<std::string>& scene_field_names();

/// Reads, overrides and validates a scene file.
///
/// @param file       the TOML scene.
/// @param overrides  "key=value" strings from `--set`: key is dotted ("discretization.h",
///                   "problem.boundary[0].alpha"); value is a TOML value (`0.02`, `"3h"`, `true`,
///                   `[1, 2, 3]`); text that is not a TOML value is taken as a string, so
///                   `--set problem.source=x*y` works unquoted. An override may add a key the file
///                   omits but never an unknown one.
/// @throw SceneError (file, line, key, problem, fix) for: a TOML syntax error, an unknown key or
///        table, a wrong type, a missing required value, an out-of-range number, an unknown name
///        (shape, kernel, formulation, boundary type, field, ...), a length that is neither a
///        number nor "k h", an expression that does not parse over its variables, or a bad
///        override. InputError when the file cannot be read.
Scene load_scene(const std::filesystem::path& file, const std::vector<std::string>& overrides = {});

/// As load_scene, from text; `name` stands for the file in messages and `base` resolves relative
/// mesh paths.
Scene parse_scene(std::string_view text, const std::string& name, const std::filesystem::path& base,
                  const std::vector<std::string>& overrides = {});

/// Variables of each expression kind, in the order the solve job passes values.
const std::vector<std::string>& volume_variables();    // x, y, z, t
const std::vector<std::string>& boundary_variables();  // x, y, z, nx, ny, nz, t, u (flux g)
const std::vector<std::string>& surface_variables();   // x, y, z, nx, ny, nz, t (u_inf, value)
const std::vector<std::string>& region_variables();    // x, y, z, nx, ny, nz

}  // namespace nlgeo::app
