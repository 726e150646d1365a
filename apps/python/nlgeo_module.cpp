// The Python module `nlgeo` (pybind11): meshes from files or NumPy arrays, exact signed distances
// with the robust sign, the `sdf` job on a grid and the `solve` job on a scene, NumPy arrays in and
// out. Arrays the C++ side computes are handed to NumPy without a copy (a capsule owns the buffer);
// float64 C-contiguous inputs are read in place. The GIL is released during every long call;
// Ctrl-C stops a job cleanly and surfaces as KeyboardInterrupt; the library's errors become
// nlgeo.InputError, nlgeo.ParameterError, ... carrying the CLI's one-line message.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>
#include <tbb/blocked_range.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <iostream>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/mesh_check.hpp>
#include <nlgeo/geometry/mesh_io.hpp>
#include <nlgeo/geometry/mesh_orientation.hpp>
#include <nlgeo/geometry/named_enum.hpp>
#include <nlgeo/nonlocal/solver.hpp>

#include "apps/common/json_report.hpp"
#include "apps/common/scene.hpp"
#include "apps/common/sdf_job.hpp"
#include "apps/common/solve_job.hpp"
#include "apps/common/terminal_progress.hpp"

namespace py = pybind11;

namespace nlgeo::python {
namespace {

using app::Interrupted;
static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 arrays are handed to NumPy as (n, 3) float64");

// --- Arrays ------------------------------------------------------------------------------------

/// A NumPy array over `values` without a copy: the vector moves to the heap and a capsule owns it.
/// `strides` empty: C order.
template <class T, class Element = T>
py::array_t<Element> owning_array(std::vector<T>&& values, std::vector<py::ssize_t> shape, std::vector<py::ssize_t> strides = {}) {
  auto heap = std::make_unique<std::vector<T>>(std::move(values));
  auto* data = reinterpret_cast<Element*>(heap->data());
  py::capsule owner(heap.get(), [](void* p) { delete static_cast<std::vector<T>*>(p); });
  heap.release();
  if (strides.empty()) return py::array_t<Element>(shape, data, owner);
  return py::array_t<Element>(shape, strides, data, owner);
}

/// (n, 3) float64 array over a vector of points, without a copy.
py::array_t<double> points_array(std::vector<Vec3>&& points) {
  const auto n = static_cast<py::ssize_t>(points.size());
  return owning_array<Vec3, double>(std::move(points), {n, 3});
}

/// A read-only NumPy view of memory owned by `base` (a Python object that keeps it alive).
template <class T>
py::array_t<T> view(const T* data, std::vector<py::ssize_t> shape, py::handle base) {
  py::array_t<T> a(shape, data, base);
  a.attr("setflags")(py::arg("write") = false);
  return a;
}

/// A JSON report as Python dicts and lists (NaN becomes None, as in report.json).
py::object to_python(const nlohmann::json& value) {
  return py::module_::import("json").attr("loads")(value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

py::object simple_namespace(const py::dict& values) { return py::module_::import("types").attr("SimpleNamespace")(**values); }

// --- Threads and Ctrl-C ------------------------------------------------------------------------

/// tbb's thread count for the duration of a call; 0 leaves all cores.
class ThreadLimit {
 public:
  explicit ThreadLimit(int threads) {
    if (threads < 0) throw ParameterError("threads: " + std::to_string(threads) + " is negative; pass 0 for all cores or a count");
    if (threads > 0) limit_.emplace(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
  }

 private:
  std::optional<tbb::global_control> limit_;
};

/// The Python exception a signal handler raised during a job (KeyboardInterrupt for Ctrl-C), kept
/// until the job has unwound and re-raised then instead of the Interrupted that stopped the job.
thread_local PyObject *pending_type = nullptr, *pending_value = nullptr, *pending_traceback = nullptr;

/// Polls Python's signal handlers from a job running without the GIL: only on the thread that
/// released it (Python runs handlers on the main thread alone), at most every 20 ms, by taking the
/// GIL briefly. A handler that raised stops the job with the CLI's Interrupted.
class SignalPoll {
 public:
  void operator()(const ProgressEvent& where) {
    if (std::this_thread::get_id() != owner_) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < std::chrono::milliseconds(20)) return;
    last_ = now;
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() == 0) return;
    PyErr_Fetch(&pending_type, &pending_value, &pending_traceback);
    throw Interrupted("interrupted by Ctrl-C (SIGINT) during " + describe(where) + "; no results were written", SIGINT);
  }

 private:
  std::thread::id owner_ = std::this_thread::get_id();
  std::chrono::steady_clock::time_point last_{};
};

/// Interrupted → the Python exception the signal handler raised (with the job's message added as
/// a note: where it stopped, and that nothing was written), else KeyboardInterrupt.
void raise_interrupted(const Interrupted& e) {
  if (pending_type != nullptr) {
    PyErr_NormalizeException(&pending_type, &pending_value, &pending_traceback);
    if (pending_value != nullptr && PyObject_HasAttrString(pending_value, "add_note") != 0) {
      PyObject* noted = PyObject_CallMethod(pending_value, "add_note", "s", e.what());
      if (noted == nullptr) PyErr_Clear();
      Py_XDECREF(noted);
    }
    PyErr_Restore(pending_type, pending_value, pending_traceback);
    pending_type = pending_value = pending_traceback = nullptr;
    return;
  }
  PyErr_SetString(PyExc_KeyboardInterrupt, e.what());
}

// --- Meshes --------------------------------------------------------------------------------------

/// A mesh as Python holds it, with its exact-distance backend built on first use.
struct Mesh {
  TriangleMesh mesh;
  std::string name = "mesh";
  std::once_flag built;
  std::unique_ptr<ExactDistance> exact;

  /// ExactDistance of the mesh oriented as `sdf` and `solve` orient it (triangles reversed only,
  /// so triangle ids stay those of `mesh`). Call without the GIL.
  const ExactDistance& distance() {
    std::call_once(built, [this] {
      const OrientationFix fix = outward_orientation(mesh);
      if (fix.flipped.empty()) {
        exact = std::make_unique<ExactDistance>(mesh);
      } else {
        exact = std::make_unique<ExactDistance>(apply_orientation(mesh, fix));
      }
    });
    return *exact;
  }
};
using MeshPtr = std::shared_ptr<Mesh>;

MeshPtr load(const std::filesystem::path& path, double scale, const Vec3& translate, bool weld) {
  auto m = std::make_shared<Mesh>();
  m->name = path.string();
  const MeshLoadOptions options{.scale = scale, .translate = translate, .weld = weld};
  py::gil_scoped_release release;
  m->mesh = load_mesh(path, options);
  return m;
}

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using IntArray = py::array_t<int, py::array::c_style | py::array::forcecast>;

void require_rows_of_three(const py::array& a, const std::string& what) {
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw ParameterError("Mesh: " + what + " must be an (n, 3) array, got " + std::to_string(a.ndim()) + " dimensions" +
                         (a.ndim() >= 2 ? " with " + std::to_string(a.shape(a.ndim() - 1)) + " columns" : std::string()));
}

/// The checks load_mesh makes on a file, on arrays: finite coordinates, indices in range.
void check_arrays(const TriangleMesh& m) {
  for (std::size_t v = 0; v < m.vertices.size(); ++v)
    if (!all_finite(m.vertices[v]))
      throw InputError("Mesh: vertex " + std::to_string(v) + " has a non-finite coordinate; remove or fix it");
  const auto n = static_cast<int>(m.vertices.size());
  for (std::size_t t = 0; t < m.triangles.size(); ++t)
    for (int c : m.triangles[t])
      if (c < 0 || c >= n)
        throw InputError("Mesh: triangle " + std::to_string(t) + " has vertex index " + std::to_string(c) + ", outside 0.." +
                         std::to_string(n - 1) + "; indices are 0-based into the vertex array");
  if (m.triangles.empty()) throw InputError("Mesh: no triangles; pass an (m, 3) array of vertex indices");
}

MeshPtr from_arrays(const DoubleArray& vertices, const IntArray& triangles, std::optional<IntArray> regions,
                    std::optional<std::vector<std::string>> region_names, bool weld, const std::string& name) {
  require_rows_of_three(vertices, "vertices");
  require_rows_of_three(triangles, "triangles");
  auto m = std::make_shared<Mesh>();
  m->name = name;
  const auto* v = reinterpret_cast<const Vec3*>(vertices.data());
  const auto* t = reinterpret_cast<const std::array<int, 3>*>(triangles.data());
  m->mesh.vertices.assign(v, v + vertices.shape(0));
  m->mesh.triangles.assign(t, t + triangles.shape(0));
  m->mesh.region_names = region_names.value_or(std::vector<std::string>{name});
  if (regions) {
    if (regions->ndim() != 1 || regions->shape(0) != triangles.shape(0))
      throw ParameterError("Mesh: regions must hold one region index per triangle");
    m->mesh.triangle_region.assign(regions->data(), regions->data() + regions->shape(0));
  } else {
    m->mesh.triangle_region.assign(m->mesh.triangles.size(), 0);
  }
  for (int r : m->mesh.triangle_region)
    if (r < 0 || static_cast<std::size_t>(r) >= m->mesh.region_names.size())
      throw ParameterError("Mesh: region index " + std::to_string(r) + " has no name in region_names");
  check_arrays(m->mesh);
  if (weld) m->mesh = weld_identical_vertices(m->mesh);
  return m;
}

py::dict check(Mesh& m, bool self_intersections) {
  MeshReport report;
  {
    py::gil_scoped_release release;
    report = check_mesh(m.mesh, {.self_intersections = self_intersections});
  }
  return to_python(app::to_json(report));
}

// --- Signed distance at points --------------------------------------------------------------------

/// s, normals, closest points and closest triangles at `points` (shape (..., 3)).
py::tuple signed_distance(Mesh& m, const DoubleArray& points, int threads) {
  if (points.ndim() < 1 || points.shape(points.ndim() - 1) != 3)
    throw ParameterError("signed_distance: points must be an array of shape (..., 3), one point per row");
  std::vector<py::ssize_t> shape(points.shape(), points.shape() + points.ndim() - 1), shape3 = shape;
  shape3.push_back(3);
  const auto n = static_cast<std::size_t>(points.size() / 3);
  py::array_t<double> s(shape), normal(shape3), closest(shape3);
  py::array_t<std::int32_t> triangle(shape);
  double *ps = s.mutable_data(), *pn = normal.mutable_data(), *pp = closest.mutable_data();
  std::int32_t* pt = triangle.mutable_data();
  const double* x = points.data();
  {
    py::gil_scoped_release release;
    ThreadLimit limit(threads);
    SignalPoll poll;
    const ExactDistance& field = m.distance();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const tbb::blocked_range<std::size_t>& range) {
      poll(ProgressEvent{"the signed distances"});
      for (std::size_t i = range.begin(); i < range.end(); ++i) {
        const SurfacePoint q = field.query({x[3 * i], x[3 * i + 1], x[3 * i + 2]});
        ps[i] = q.s;
        pt[i] = q.triangle;
        for (std::size_t c = 0; c < 3; ++c) {
          pn[3 * i + c] = q.normal[c];
          pp[3 * i + c] = q.closest[c];
        }
      }
    });
  }
  return py::make_tuple(s, normal, closest, triangle);
}

// --- The sdf job on a grid ---------------------------------------------------------------------------

/// One of the libraries' enums by its name (to_string).
template <class Enum, std::size_t N>
Enum choice(const std::string& key, const std::string& value, const std::array<Enum, N>& values) {
  for (Enum e : values)
    if (to_string(e) == value) return e;
  throw ParameterError(key + ": '" + value + "' is not one of " + joined_names<Enum>(values));
}

/// The sdf job's results: band nodes, their fields (no copies), the grid and the report.
py::object sdf_result(app::SdfResult&& result, const std::string& name) {
  ActiveSet& active = result.band.active;
  const auto n = static_cast<py::ssize_t>(active.size());
  std::vector<Vec3> positions(active.size());
  {
    py::gil_scoped_release release;
    for (std::size_t a = 0; a < active.size(); ++a) positions[a] = active.position(a);
  }
  py::dict fields;
  for (GridField& f : result.fields) {
    std::vector<py::ssize_t> shape{n};
    if (f.components > 1) shape.push_back(f.components);
    fields[py::str(f.name)] = owning_array(std::move(f.values), shape);
  }
  result.report["file"] = name;
  result.report["repairs"] = app::to_json(result.prepared.log);
  const UniformGrid& g = active.grid;
  py::dict out;
  out["points"] = points_array(std::move(positions));
  out["nodes"] = owning_array(std::move(active.nodes), {n});
  out["fields"] = fields;
  out["origin"] = py::make_tuple(g.origin[0], g.origin[1], g.origin[2]);
  out["spacing"] = g.spacing;
  out["dims"] = py::make_tuple(g.dims[0], g.dims[1], g.dims[2]);
  out["warnings"] = result.warnings;
  out["report"] = to_python(result.report);
  return simple_namespace(out);
}

/// The sdf_grid keywords: the CLI's options without the dashes.
void check_keywords(const py::kwargs& options) {
  static const std::vector<std::string> known{"band",    "horizon", "backend", "sign",   "surface",   "crease_angle", "layer_kernel",
                                              "epsilon", "sigma",   "phase",   "fields", "curvature", "repair",       "self_intersections",
                                              "threads"};
  for (const auto& item : options) {
    const auto key = item.first.cast<std::string>();
    if (std::find(known.begin(), known.end(), key) == known.end()) throw ParameterError("sdf_grid: unknown option '" + key + "'");
  }
}

py::object sdf_grid(Mesh& m, double voxel, const py::kwargs& options) {
  check_keywords(options);
  app::SdfSettings s;
  s.voxel = voxel;
  s.name = m.name;
  auto get = [&](const char* key, auto fallback) {
    using T = decltype(fallback);
    return options.contains(key) ? options[key].cast<T>() : fallback;
  };
  s.band = get("band", 0.0);
  s.horizon = get("horizon", 0.0);
  s.backend = choice("backend", get("backend", std::string("exact")), kDistanceBackends);
  s.sign = choice("sign", get("sign", std::string("auto")), kSignSources);
  s.surface = choice("surface", get("surface", std::string("flat")), kSurfaceChoices);
  s.crease_angle = get("crease_angle", 30.0);
  s.layer = {.kernel = parse_layer_kernel(get("layer_kernel", std::string("constant"))),
             .epsilon = get("epsilon", 0.0),
             .sigma = get("sigma", 1.0)};
  s.phase = parse_phase_field(get("phase", std::string("clamp")));
  s.fields = get("fields", std::vector<std::string>{});
  s.curvature = get("curvature", true);
  s.preparation = {.repair = get("repair", false), .self_intersections = get("self_intersections", true)};
  const int threads = get("threads", 0);
  std::optional<app::SdfResult> result;
  {
    py::gil_scoped_release release;
    ThreadLimit limit(threads);
    SignalPoll poll;
    s.progress = [&poll](const ProgressEvent& where) { poll(where); };
    result.emplace(app::run_sdf(m.mesh, s));
  }
  return sdf_result(std::move(*result), m.name);
}

// --- The solve job ---------------------------------------------------------------------------------

toml::array to_toml_array(py::handle list, const std::string& key);
toml::table to_toml_table(py::handle dict, const std::string& key);

/// One Python value as TOML, handed to `put` (a table's or an array's inserter).
template <class Put>
void put_value(py::handle v, const std::string& key, Put&& put) {
  if (py::isinstance<py::bool_>(v)) return put(v.cast<bool>());
  if (py::isinstance<py::int_>(v)) return put(v.cast<std::int64_t>());
  if (py::isinstance<py::float_>(v)) return put(v.cast<double>());
  if (py::isinstance<py::str>(v)) return put(v.cast<std::string>());
  if (py::isinstance<py::dict>(v)) return put(to_toml_table(v, key));
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v)) return put(to_toml_array(v, key));
  if (py::hasattr(v, "__fspath__")) return put(py::str(v.attr("__fspath__")()).cast<std::string>());
  if (py::hasattr(v, "__index__")) return put(py::int_(py::reinterpret_borrow<py::object>(v)).cast<std::int64_t>());  // NumPy integers
  if (py::hasattr(v, "__float__")) return put(py::float_(py::reinterpret_borrow<py::object>(v)).cast<double>());
  throw app::SceneError("<dict>: " + key + ": a Python " + py::str(py::type::of(v).attr("__name__")).cast<std::string>() +
                        " is not a TOML value; use a number, a string, a bool, a list or a dict");
}

toml::array to_toml_array(py::handle list, const std::string& key) {
  toml::array a;
  std::size_t i = 0;
  for (py::handle item : list) put_value(item, key + "[" + std::to_string(i++) + "]", [&](auto&& x) { a.push_back(std::move(x)); });
  return a;
}

toml::table to_toml_table(py::handle dict, const std::string& key) {
  toml::table t;
  for (auto [k, v] : py::reinterpret_borrow<py::dict>(dict)) {
    const auto name = py::str(k).cast<std::string>();
    put_value(v, key.empty() ? name : key + "." + name, [&](auto&& x) { t.insert_or_assign(name, std::move(x)); });
  }
  return t;
}

/// A scene from a file (str or os.PathLike naming one), TOML text, or a dict of TOML values.
app::Scene scene_of(py::handle scene, const std::vector<std::string>& overrides) {
  const std::filesystem::path cwd = std::filesystem::current_path();
  if (py::isinstance<py::dict>(scene)) {
    std::ostringstream text;
    text << to_toml_table(scene, "");
    py::gil_scoped_release release;
    return app::parse_scene(text.str(), "<dict>", cwd, overrides);
  }
  if (!py::isinstance<py::str>(scene) && !py::hasattr(scene, "__fspath__"))
    throw ParameterError("solve: scene must be a file name, TOML text or a dict");
  const auto text = py::str(py::module_::import("os").attr("fspath")(scene)).cast<std::string>();
  std::error_code ec;
  const bool toml_text = py::isinstance<py::str>(scene) && !std::filesystem::exists(text, ec) &&
                         (text.find('\n') != std::string::npos || text.find('=') != std::string::npos);
  py::gil_scoped_release release;
  return toml_text ? app::parse_scene(text, "<string>", cwd, overrides) : app::load_scene(text, overrides);
}

/// The solution on the points (no copies), on the grid (NaN off the points, indexed [i, j, k]).
void add_solution(py::dict& out, app::SolveFields&& f) {
  const UniformGrid& g = f.points.grid;
  const auto n = static_cast<py::ssize_t>(f.points.size());
  std::vector<Vec3> positions(f.points.size());
  std::vector<double> dense;
  {
    py::gil_scoped_release release;
    dense.assign(static_cast<std::size_t>(g.node_count()), std::numeric_limits<double>::quiet_NaN());
    for (std::size_t a = 0; a < f.points.size(); ++a) {
      positions[a] = f.points.position(a);
      dense[static_cast<std::size_t>(f.points.nodes[a])] = f.solution[a];
    }
  }
  const auto d = sizeof(double);
  out["grid_solution"] = owning_array(
      std::move(dense), {g.dims[0], g.dims[1], g.dims[2]},
      {static_cast<py::ssize_t>(d), static_cast<py::ssize_t>(d) * g.dims[0], static_cast<py::ssize_t>(d) * g.dims[0] * g.dims[1]});
  out["points"] = points_array(std::move(positions));
  out["solution"] = owning_array(std::move(f.solution), {n});
  out["nodes"] = owning_array(std::move(f.points.nodes), {n});
  out["origin"] = py::make_tuple(g.origin[0], g.origin[1], g.origin[2]);
  out["spacing"] = g.spacing;
  out["dims"] = py::make_tuple(g.dims[0], g.dims[1], g.dims[2]);
  out["time"] = f.time;
}

py::object solve(py::handle scene_arg, const std::vector<std::string>& overrides, std::optional<std::filesystem::path> out, int threads,
                 bool progress) {
  const app::Scene scene = scene_of(scene_arg, overrides);
  py::object temporary = py::none();
  if (!out) {
    temporary = py::module_::import("tempfile").attr("TemporaryDirectory")(py::arg("prefix") = "nlgeo-solve-");
    out = std::filesystem::path(temporary.attr("name").cast<std::string>()) / "out";
  }
  std::optional<app::SolveResult> result;
  {
    py::gil_scoped_release release;
    ThreadLimit limit(threads);
    SignalPoll poll;
    app::Progress bar(app::progress_mode(!progress), std::cerr, [&poll](const ProgressEvent& where) { poll(where); });
    result.emplace(app::run_solve(scene, *out, bar));
  }
  py::dict values;
  values["report"] = to_python(result->report);
  values["files"] = result->files;
  values["out"] = temporary.is_none() ? py::cast(*out) : py::none();
  for (const char* key : {"points", "solution", "nodes", "grid_solution", "origin", "spacing", "dims", "time"}) values[key] = py::none();
  if (result->fields) add_solution(values, std::move(*result->fields));
  if (!temporary.is_none()) temporary.attr("cleanup")();
  return simple_namespace(values);
}

// --- The module -------------------------------------------------------------------------------------

/// The exception types, created once and never freed (they outlive the interpreter's teardown).
struct ErrorTypes {
  PyObject *error, *input, *parameter, *output, *scene, *convergence;
} errors{};

PyObject* new_error(py::module_& m, const char* name, PyObject* base, const char* doc) {
  PyObject* type = PyErr_NewExceptionWithDoc((std::string("nlgeo.") + name).c_str(), doc, base, nullptr);
  if (type == nullptr) throw py::error_already_set();
  m.add_object(name, type);
  return type;
}

void register_errors(py::module_& m) {
  errors.error = new_error(m, "Error", PyExc_RuntimeError, "Base class of the errors nlgeo raises on purpose (the CLI's message).");
  errors.input = new_error(m, "InputError", errors.error, "A file is missing or malformed, or the data are unusable.");
  errors.parameter = new_error(m, "ParameterError", errors.error, "A parameter is out of its valid range.");
  errors.output = new_error(m, "OutputError", errors.error, "An output file or directory cannot be written.");
  errors.scene = new_error(m, "SceneError", errors.parameter, "A scene cannot be used (FILE:LINE: KEY: problem; fix).");
  errors.convergence = new_error(m, "ConvergenceError", errors.error, "The solver did not converge.");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Interrupted& e) {
      raise_interrupted(e);
    } catch (const app::SceneError& e) {
      PyErr_SetString(errors.scene, e.what());
    } catch (const InputError& e) {
      PyErr_SetString(errors.input, e.what());
    } catch (const ParameterError& e) {
      PyErr_SetString(errors.parameter, e.what());
    } catch (const OutputError& e) {
      PyErr_SetString(errors.output, e.what());
    } catch (const ConvergenceError& e) {
      PyErr_SetString(errors.convergence, e.what());
    } catch (const Error& e) {
      PyErr_SetString(errors.error, e.what());
    }
  });
}

void register_mesh(py::module_& m) {
  py::class_<Mesh, MeshPtr>(m, "Mesh", "A triangle mesh with named boundary regions (immutable).")
      .def(py::init(&from_arrays), py::arg("vertices"), py::arg("triangles"), py::arg("regions") = py::none(),
           py::arg("region_names") = py::none(), py::arg("weld") = true, py::arg("name") = "mesh",
           "From an (n, 3) float array of vertices and an (m, 3) int array of 0-based triangles (counter-clockwise seen from "
           "outside); regions: one index per triangle into region_names. weld merges bit-identical vertices, as load_mesh does.")
      .def_property_readonly(
          "vertices",
          [](py::object self) {
            const TriangleMesh& t = self.cast<Mesh&>().mesh;
            return view(t.vertices.front().data(), {static_cast<py::ssize_t>(t.vertices.size()), 3}, self);
          },
          "(n, 3) float64, read-only view")
      .def_property_readonly(
          "triangles",
          [](py::object self) {
            const TriangleMesh& t = self.cast<Mesh&>().mesh;
            return view(t.triangles.front().data(), {static_cast<py::ssize_t>(t.triangles.size()), 3}, self);
          },
          "(m, 3) int32, read-only view")
      .def_property_readonly(
          "regions",
          [](py::object self) {
            const TriangleMesh& t = self.cast<Mesh&>().mesh;
            return view(t.triangle_region.data(), {static_cast<py::ssize_t>(t.triangle_region.size())}, self);
          },
          "(m,) int32 region index per triangle, read-only view")
      .def_property_readonly("region_names", [](const Mesh& self) { return self.mesh.region_names; })
      .def_property_readonly("name", [](const Mesh& self) { return self.name; })
      .def("check", &check, py::arg("self_intersections") = true, "What `nlgeo check` reports (its \"mesh\" object), as a dict.")
      .def("__repr__", [](const Mesh& self) {
        return "<nlgeo.Mesh '" + self.name + "': " + std::to_string(self.mesh.vertices.size()) + " vertices, " +
               std::to_string(self.mesh.triangles.size()) + " triangles>";
      });
}

}  // namespace
}  // namespace nlgeo::python

PYBIND11_MODULE(nlgeo, m) {
  using namespace nlgeo::python;  // NOLINT: the module's own functions
  using nlgeo::Vec3;
  m.doc() = "nlgeo: exact signed distances, narrow-band fields and nonlocal diffusion on meshes (NumPy arrays in and out).";
  m.attr("__version__") = "0.1.0";
  register_errors(m);
  register_mesh(m);
  m.def("load_mesh", &load, py::arg("path"), py::arg("scale") = 1.0, py::arg("translate") = Vec3{0.0, 0.0, 0.0}, py::arg("weld") = true,
        "Loads an STL, OBJ, PLY or OFF file (world = scale * file + translate), as `nlgeo check` and `nlgeo sdf` read it.");
  m.def("signed_distance", &signed_distance, py::arg("mesh"), py::arg("points"), py::arg("threads") = 0,
        "Exact signed distance (negative inside) at points of shape (..., 3): returns (s, normals, closest points, triangle ids). "
        "The sign is the exact pseudo-normal test on closed meshes and the generalised winding number otherwise, after "
        "orienting the mesh as sdf and solve do, so open and misoriented meshes get the right sign.");
  m.def("sdf_grid", &sdf_grid, py::arg("mesh"), py::arg("voxel"),
        "The `nlgeo sdf` job: keyword options band, horizon, epsilon, sigma, layer_kernel, phase, backend, sign, surface, "
        "crease_angle, fields, repair, curvature, self_intersections, threads (as the CLI's --options). Returns a namespace with "
        "points and nodes of the band, fields (name -> array per band node), origin, spacing, dims, warnings and report.");
  m.def("solve", &solve, py::arg("scene"), py::arg("set") = std::vector<std::string>{}, py::arg("out") = py::none(), py::arg("threads") = 0,
        py::arg("progress") = true,
        "The `nlgeo solve` job on a scene file, TOML text or dict; set: 'key=value' overrides as --set. Writes into out (default: "
        "a temporary directory, removed) and returns points, solution, nodes, grid_solution ([i, j, k], NaN off the points), "
        "origin, spacing, dims, time, report, files, out.");
}
