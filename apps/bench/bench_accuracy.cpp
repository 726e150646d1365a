#include "apps/bench/bench_accuracy.hpp"

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <thread>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/atomic_file.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/mesh_io.hpp>
#include <nlgeo/nonlocal/verification.hpp>

#include "apps/common/resource_paths.hpp"

namespace nlgeo::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

// --- The problem: u* = sin(2x) + z cos(3y) + x y, −Δu* = f, Robin α = 1 (κ∂u/∂n = −(u − u∞)). -----
constexpr const char* kExact = "sin(2*x) + z*cos(3*y) + x*y";
constexpr const char* kSource = "4*sin(2*x) + 9*z*cos(3*y)";
constexpr const char* kAmbient = "sin(2*x) + z*cos(3*y) + x*y + (2*cos(2*x) + y)*nx + (-3*z*sin(3*y) + x)*ny + cos(3*y)*nz";

struct Case {
  std::string name;
  std::string geometry;  // the [geometry] table's body
  std::string mesh;      // the mesh file, empty for a shape
  std::vector<double> h;
  std::string peer;  // the peer's domain option ("--shape ball", "--mesh FILE"), empty: none
};

struct Method {
  std::string name;
  std::string discretization;  // extra [discretization] keys
  std::string formulation;
  bool ratio_sweep = false;  // swept in δ/h ∈ {2, 3, 4}, not only 3
};

std::string mesh_dir() { return (data_dir() / "meshes").string() + "/"; }

const std::vector<Case>& cases() {
  static const std::vector<Case> all{
      {"ball", "shape = \"ball\"\nradius = 0.5\n", "", {1.0 / 16, 1.0 / 24, 1.0 / 32, 1.0 / 48, 1.0 / 64, 1.0 / 96}, "--shape ball"},
      {"disc", "shape = \"disc\"\nradius = 0.5\n", "", {1.0 / 32, 1.0 / 64, 1.0 / 128, 1.0 / 256}, ""},
      {"interval", "shape = \"interval\"\nmin = 0.0\nmax = 1.0\n", "", {1.0 / 64, 1.0 / 128, 1.0 / 256, 1.0 / 512, 1.0 / 1024}, ""},
      {"torus",
       "mesh = \"" + mesh_dir() + "torus.obj\"\n",
       mesh_dir() + "torus.obj",
       {0.05, 0.04, 0.03, 0.025, 0.02},
       "--mesh " + mesh_dir() + "torus.obj"},
      {"bracket",
       "mesh = \"" + mesh_dir() + "l_bracket.obj\"\nsurface = \"flat\"\nnormals = \"face\"\n",
       mesh_dir() + "l_bracket.obj",
       {1.0 / 24, 1.0 / 32, 1.0 / 48, 1.0 / 64, 1.0 / 96},
       "--mesh " + mesh_dir() + "l_bracket.obj"},
  };
  return all;
}

const std::vector<Method>& methods() {
  static const std::vector<Method> all{
      {"vc-local", "", "vc-local", true},
      {"vc-local-no-moment", "moment_correction = false\n", "vc-local", false},
      {"vc-local-plain-layer", "layer = \"kernel\"\ncut_cells = false\n", "vc-local", false},
      {"vc-local-plain-no-moment", "layer = \"kernel\"\ncut_cells = false\nmoment_correction = false\n", "vc-local", false},
      {"vc-nonlocal", "", "vc-nonlocal", false},
      {"ddm", "", "ddm", false},
      {"csr-sph", "", "csr-sph", false},
      {"sph", "", "sph", false},
  };
  return all;
}

template <class T>
const T& named(const std::vector<T>& all, const std::string& name, const char* what) {
  for (const T& t : all)
    if (t.name == name) return t;
  std::string valid;
  for (const T& t : all) valid += (valid.empty() ? "" : ", ") + t.name;
  throw ParameterError("bench accuracy: unknown " + std::string(what) + " '" + name + "'; valid: " + valid);
}

std::string scene_text(const Case& c, const Method& m, double h, double ratio) {
  std::ostringstream s;
  s.precision(17);
  s << "[geometry]\n"
    << c.geometry << "\n[discretization]\nh = " << h << "\ndelta = \"" << ratio << "h\"\n"
    << m.discretization << "\n[problem]\nformulation = \"" << m.formulation << "\"\nsource = \"" << kSource << "\"\nexact = \"" << kExact
    << "\"\n\n[[problem.boundary]]\ntype = \"robin\"\nalpha = 1\nu_inf = \"" << kAmbient << "\"\n\n[output]\nfields = [\"solution\"]\n";
  return s.str();
}

// --- One run, from outside: a child process, its wall time and peak memory. --------------------
struct ChildResult {
  int exit_code = -1;
  bool timed_out = false;
  double wall = 0.0;
  long peak_rss_kb = 0;
};

ChildResult run_child(const std::vector<std::string>& argv, const fs::path& log, double timeout) {
  std::fflush(stdout);  // or the child inherits the unwritten buffer and writes it again
  std::fflush(stderr);
  const auto t0 = Clock::now();
  const pid_t pid = ::fork();
  if (pid < 0) throw OutputError("bench accuracy: cannot start a run (fork failed)");
  if (pid == 0) {
    std::vector<char*> args;
    for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    if (std::freopen(log.c_str(), "w", stdout) == nullptr || std::freopen(log.c_str(), "a", stderr) == nullptr) ::_exit(126);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  ChildResult r;
  int status = 0;
  rusage usage{};
  while (true) {
    const pid_t done = ::wait4(pid, &status, WNOHANG, &usage);
    if (done == pid) break;
    if (std::chrono::duration<double>(Clock::now() - t0).count() > timeout && !r.timed_out) {
      ::kill(pid, SIGKILL);
      r.timed_out = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  r.wall = std::chrono::duration<double>(Clock::now() - t0).count();
  r.peak_rss_kb = usage.ru_maxrss;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

std::string last_line(const fs::path& log) {
  std::ifstream in(log);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
}

struct Record {
  std::string case_name, method, formulation;
  double ratio = 0.0, h = 0.0;
  bool ok = false;
  std::string message;
  double points = 0.0, nonzeros = 0.0, iterations = 0.0;
  double compute = 0.0, wall = 0.0, peak_rss_kb = 0.0;
  double l1 = 0.0, l2 = 0.0, linf = 0.0, l2_relative = 0.0;
  double flux = 0.0, flux_error = 0.0;
  int threads = 0;
  bool scaling = false;  // a run of the points sweep, not of an accuracy sweep
  json stages = json::object();
};

/// ∫_Γ ∇u*·n and ∫_Γ |∇u*·n| of the case's surface (the analytic shape by quadrature on a fine
/// tessellation, a mesh on its own facets): the exact flux into Ω and its scale.
std::pair<double, double> flux_reference(const Case& c) {
  double total = 0.0, scale = 0.0;
  auto add = [&](const Vec3& x, const Vec3& n, double area) {
    const double q = dot(manufactured_gradient(x), n) * area;
    total += q;
    scale += std::abs(q);
  };
  if (c.name == "interval") {
    add({0.0, 0.0, 0.0}, {-1.0, 0.0, 0.0}, 1.0);
    add({1.0, 0.0, 0.0}, {1.0, 0.0, 0.0}, 1.0);
    return {total, scale};
  }
  if (c.name == "disc") {
    const int m = 1 << 14;
    for (int k = 0; k < m; ++k) {
      const double t = 2.0 * std::numbers::pi * (k + 0.5) / m;
      add({0.5 * std::cos(t), 0.5 * std::sin(t), 0.0}, {std::cos(t), std::sin(t), 0.0}, std::numbers::pi / m);
    }
    return {total, scale};
  }
  const TriangleMesh mesh = c.mesh.empty() ? tessellate_ball({0.0, 0.0, 0.0}, 0.5, 6) : load_mesh(c.mesh);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Vec3 a = mesh.vertices[static_cast<std::size_t>(tri[0])], b = mesh.vertices[static_cast<std::size_t>(tri[1])],
               d = mesh.vertices[static_cast<std::size_t>(tri[2])];
    const Vec3 an = 0.5 * cross(b - a, d - a);
    const double area = norm(an);
    if (!(area > 0.0)) continue;
    // The edge midpoints: exact for quadratics on a flat triangle.
    for (const Vec3& x : {0.5 * (a + b), 0.5 * (b + d), 0.5 * (d + a)}) add(x, (1.0 / area) * an, area / 3.0);
  }
  return {total, scale};
}

void read_report(const fs::path& file, Record& r, const std::pair<double, double>& flux_star) {
  std::ifstream in(file);
  const json report = json::parse(in);
  r.points = report.value("points", 0.0);
  r.iterations = report["solver"].value("total_iterations", 0.0);
  for (const json& s : report["stages"]) {
    if (s.value("status", "") != "run") continue;
    r.stages[s["stage"].get<std::string>()] = s["seconds"];
    r.compute += s["seconds"].get<double>();
    if (s.contains("nonzeros")) r.nonzeros = s["nonzeros"].get<double>();
  }
  const json& e = report["errors"];
  r.l1 = e["l1"];
  r.l2 = e["l2"];
  r.linf = e["linf"];
  r.l2_relative = e["l2_relative"];
  for (const auto& [name, q] : report["flux"].items()) r.flux += q.get<double>();
  r.flux_error = std::abs(r.flux - flux_star.first) / flux_star.second;
}

Record run_nlgeo(const AccuracyBenchOptions& o, const Case& c, const Method& m, double h, double ratio, int threads,
                 const std::pair<double, double>& flux_star) {
  Record r;
  r.case_name = c.name, r.method = m.name, r.formulation = m.formulation, r.ratio = ratio, r.h = h;
  r.threads = threads;
  char tag[96];
  std::snprintf(tag, sizeof tag, "%s-%s-r%g-h%.6g-t%d", c.name.c_str(), m.name.c_str(), ratio, h, threads);
  const fs::path dir = fs::path(o.out) / "runs" / tag;
  fs::create_directories(dir);
  std::ofstream(dir / "scene.toml") << scene_text(c, m, h, ratio);
  std::vector<std::string> argv{o.nlgeo, "solve", (dir / "scene.toml").string(), "--out", (dir / "out").string(), "--quiet"};
  if (threads > 0) argv.insert(argv.end(), {"--threads", std::to_string(threads)});
  const ChildResult child = run_child(argv, dir / "log.txt", o.timeout_seconds);
  r.wall = child.wall;
  r.peak_rss_kb = static_cast<double>(child.peak_rss_kb);
  r.ok = child.exit_code == 0 && fs::exists(dir / "out" / "report.json");
  if (child.timed_out)
    r.message = "timeout after " + format_number(o.timeout_seconds) + " s";
  else if (!r.ok)
    r.message = "exit " + std::to_string(child.exit_code) + ": " + last_line(dir / "log.txt");
  if (r.ok) read_report(dir / "out" / "report.json", r, flux_star);
  fs::remove_all(dir / "out");
  return r;
}

// --- The finite-element peer. -----------------------------------------------------------------------
bool peer_available() { return std::system("/usr/bin/python3 -c 'import dolfinx, gmsh' >/dev/null 2>&1") == 0; }

Record run_peer(const AccuracyBenchOptions& o, const Case& c, int degree, double h) {
  Record r;
  r.case_name = c.name, r.method = "fem-p" + std::to_string(degree), r.formulation = "fem", r.h = h;
  char tag[96];
  std::snprintf(tag, sizeof tag, "%s-fem-p%d-h%.6g", c.name.c_str(), degree, h);
  const fs::path dir = fs::path(o.out) / "runs" / tag;
  fs::create_directories(dir);
  std::vector<std::string> argv{"/usr/bin/python3", o.peer_script};
  std::istringstream domain(c.peer);
  for (std::string w; domain >> w;) argv.push_back(w);
  argv.insert(argv.end(), {"--h", format_number(h), "--degree", std::to_string(degree), "--json", (dir / "peer.json").string()});
  const ChildResult child = run_child(argv, dir / "log.txt", o.timeout_seconds);
  r.wall = child.wall;
  r.peak_rss_kb = static_cast<double>(child.peak_rss_kb);
  json peer;
  if (std::ifstream in(dir / "peer.json"); in) peer = json::parse(in, nullptr, false);
  r.ok = child.exit_code == 0 && peer.is_object() && peer.value("ok", false);
  if (!r.ok) {
    r.message = child.timed_out ? "timeout" : peer.is_object() ? peer.value("error", std::string("failed")) : last_line(dir / "log.txt");
    return r;
  }
  r.points = peer.value("dofs", 0.0);
  r.iterations = peer.value("iterations", 0.0);
  r.compute = peer["seconds"].value("total_compute", 0.0);
  r.stages = peer["seconds"];
  r.l2 = peer.value("l2", 0.0);
  r.linf = peer.value("linf", 0.0);
  r.l2_relative = peer.value("l2_relative", 0.0);
  r.flux_error = peer.value("flux_relative_error", 0.0);
  return r;
}

// --- Tables. -------------------------------------------------------------------------------------------
const std::vector<double> kTargets{1e-2, 3e-3, 1e-3, 3e-4, 1e-4};

/// Seconds to reach relative L2 `target` along a sweep (log-log interpolation between the runs
/// that bracket it); NaN when the finest run does not reach it, −t when the coarsest already does.
double time_to(const std::vector<const Record*>& sweep, double target, bool wall) {
  for (std::size_t i = 0; i < sweep.size(); ++i) {
    const double e = sweep[i]->l2_relative, t = wall ? sweep[i]->wall : sweep[i]->compute;
    if (e > target) continue;
    if (i == 0) return -t;
    const double e0 = sweep[i - 1]->l2_relative, t0 = wall ? sweep[i - 1]->wall : sweep[i - 1]->compute;
    const double w = std::log(target / e0) / std::log(e / e0);
    return std::exp(std::log(t0) + w * std::log(t / t0));
  }
  return std::numeric_limits<double>::quiet_NaN();
}

/// Least-squares slope of log(error) against log(time).
double fitted_slope(const std::vector<const Record*>& sweep, bool wall) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const auto n = static_cast<double>(sweep.size());
  for (const Record* r : sweep) {
    const double x = std::log(wall ? r->wall : r->compute), y = std::log(r->l2_relative);
    sx += x, sy += y, sxx += x * x, sxy += x * y;
  }
  const double d = n * sxx - sx * sx;
  return sweep.size() >= 2 && d > 0.0 ? (n * sxy - sx * sy) / d : std::numeric_limits<double>::quiet_NaN();
}

std::map<std::string, std::vector<const Record*>> sweeps(const std::vector<Record>& records) {
  std::map<std::string, std::vector<const Record*>> out;
  for (const Record& r : records)
    if (r.ok && r.l2_relative > 0.0 && !r.scaling)
      out[r.case_name + " " + r.method + (r.ratio > 0.0 ? " d/h=" + format_number(r.ratio) : "")].push_back(&r);
  for (auto& [key, sweep] : out) std::sort(sweep.begin(), sweep.end(), [](const Record* a, const Record* b) { return a->h > b->h; });
  return out;
}

std::string time_text(double t) {
  if (std::isnan(t)) return "not reached";
  char s[32];
  std::snprintf(s, sizeof s, t < 0.0 ? "<= %.3g" : "%.3g", std::abs(t));
  return s;
}

void write_time_to_error(const std::vector<Record>& records, const fs::path& file) {
  AtomicFile out(file);
  out.stream() << "sweep,clock";
  for (double t : kTargets) out.stream() << ",seconds_to_" << t;
  out.stream() << ",slope\n";
  std::printf("\nseconds (end-to-end wall) to reach relative L2 error, and the fitted slope of log(error) against log(time):\n");
  std::printf("%-44s", "sweep");
  for (double t : kTargets) std::printf(" %12.0e", t);
  std::printf(" %8s %8s\n", "slope", "(compute)");
  for (const auto& [key, sweep] : sweeps(records)) {
    std::printf("%-44s", key.c_str());
    for (bool wall : {true, false}) {
      out.stream() << key << ',' << (wall ? "wall" : "compute");
      for (double t : kTargets) {
        out.stream() << ',' << time_to(sweep, t, wall);
        if (wall) std::printf(" %12s", time_text(time_to(sweep, t, wall)).c_str());
      }
      out.stream() << ',' << fitted_slope(sweep, wall) << '\n';
    }
    std::printf(" %8.2f %8.2f\n", fitted_slope(sweep, true), fitted_slope(sweep, false));
  }
  out.commit();
}

/// nlgeo's default (vc-local, δ = 3h) against each peer: the ratio of their times to each error.
void print_peer_ratios(const std::vector<Record>& records) {
  const auto all = sweeps(records);
  bool header = false;
  for (const auto& [key, sweep] : all) {
    const std::string case_name = key.substr(0, key.find(' '));
    const auto ours = all.find(case_name + " vc-local d/h=3");
    if (key.find(" fem-p") == std::string::npos || ours == all.end()) continue;
    if (!header) {
      std::printf("\ntime-to-error ratio, nlgeo (vc-local, delta = 3h) / the finite-element peer (wall; < 1: nlgeo is faster):\n");
      std::printf("%-20s", "");
      for (double t : kTargets) std::printf(" %9.0e", t);
      std::printf("\n");
      header = true;
    }
    std::printf("%-20s", key.c_str());
    for (double t : kTargets) {
      const double a = time_to(ours->second, t, true), b = time_to(sweep, t, true);
      if (a > 0.0 && b > 0.0)
        std::printf(" %9.3g", a / b);
      else
        std::printf(" %9s", "-");
    }
    std::printf("\n");
  }
}

void write_records(const std::vector<Record>& records, const fs::path& dir) {
  AtomicFile csv(dir / "accuracy.csv");
  csv.stream() << "case,method,formulation,delta_over_h,h,threads,scaling,ok,points,nonzeros,bytes_per_point,iterations,compute_seconds,"
                  "wall_seconds,peak_rss_kb,l1,l2,linf,l2_relative,flux,flux_error,message\n";
  json all = json::array();
  for (const Record& r : records) {
    const double bytes = r.points > 0.0 ? 1024.0 * r.peak_rss_kb / r.points : 0.0;
    std::string message = r.message;
    std::replace(message.begin(), message.end(), ',', ';');
    std::replace(message.begin(), message.end(), '"', '\'');
    csv.stream() << r.case_name << ',' << r.method << ',' << r.formulation << ',' << r.ratio << ',' << r.h << ',' << r.threads << ','
                 << r.scaling << ',' << r.ok << ',' << r.points << ',' << r.nonzeros << ',' << bytes << ',' << r.iterations << ','
                 << r.compute << ',' << r.wall << ',' << r.peak_rss_kb << ',' << r.l1 << ',' << r.l2 << ',' << r.linf << ','
                 << r.l2_relative << ',' << r.flux << ',' << r.flux_error << ",\"" << message << "\"\n";
    all.push_back({{"case", r.case_name},
                   {"method", r.method},
                   {"formulation", r.formulation},
                   {"delta_over_h", r.ratio},
                   {"h", r.h},
                   {"threads", r.threads},
                   {"scaling", r.scaling},
                   {"ok", r.ok},
                   {"message", r.message},
                   {"points", r.points},
                   {"nonzeros", r.nonzeros},
                   {"bytes_per_point", bytes},
                   {"iterations", r.iterations},
                   {"stages", r.stages},
                   {"compute_seconds", r.compute},
                   {"wall_seconds", r.wall},
                   {"peak_rss_kb", r.peak_rss_kb},
                   {"l1", r.l1},
                   {"l2", r.l2},
                   {"linf", r.linf},
                   {"l2_relative", r.l2_relative},
                   {"flux", r.flux},
                   {"flux_error", r.flux_error}});
  }
  csv.commit();
  AtomicFile js(dir / "accuracy.json");
  js.stream() << all.dump(1) << '\n';
  js.commit();
}

void print_record(const Record& r) {
  const std::string ratio = r.ratio > 0.0 ? "d/h=" + format_number(r.ratio) : "";
  if (!r.ok) {
    std::printf("  %-9s %-26s %-7s h=%-9.4g FAILED: %s\n", r.case_name.c_str(), r.method.c_str(), ratio.c_str(), r.h, r.message.c_str());
    return;
  }
  std::printf("  %-9s %-26s %-7s h=%-9.4g %9.0f pts %5.0f it  rel L2 %9.3e  flux err %9.2e  %7.2f s (%6.2f compute) %7.0f MB\n",
              r.case_name.c_str(), r.method.c_str(), ratio.c_str(), r.h, r.points, r.iterations, r.l2_relative, r.flux_error, r.wall,
              r.compute, r.peak_rss_kb / 1024.0);
  std::fflush(stdout);
}

/// What each route delivers on the bundled dirty meshes: nlgeo solves a cooling problem and says
/// what it repaired or worked around; the peer's mesher refuses (or not) with its message.
void dirty_meshes(const AccuracyBenchOptions& o) {
  std::printf("\ndirty meshes (a cooling problem: source 1, Robin alpha = 1 to 0): what each route delivers\n");
  for (const char* file : {"sphereWithHole.stl", "Spider_binary.stl", "moebius.obj"}) {
    const fs::path dir = fs::path(o.out) / "runs" / (std::string("dirty-") + file);
    fs::create_directories(dir);
    const double h = bounding_box(load_mesh(mesh_dir() + file)).diagonal() / 60.0;
    std::ofstream(dir / "scene.toml") << "[geometry]\nmesh = \"" << mesh_dir() << file << "\"\n\n[discretization]\nh = " << format_number(h)
                                      << "\n\n[problem]\nsource = 1\n\n[[problem.boundary]]\ntype = \"robin\"\nalpha = 1\n";
    const ChildResult ours = run_child({o.nlgeo, "solve", (dir / "scene.toml").string(), "--out", (dir / "out").string(), "--quiet"},
                                       dir / "nlgeo.txt", o.timeout_seconds);
    std::string said = ours.exit_code == 0 ? "solved" : "exit " + std::to_string(ours.exit_code) + ": " + last_line(dir / "nlgeo.txt");
    if (ours.exit_code == 0) {
      std::ifstream in(dir / "out" / "report.json");
      const json report = json::parse(in);
      said += " (" + format_number(report.value("points", 0.0)) + " points, " + std::to_string(report["warnings"].size()) + " warnings";
      said += report["warnings"].empty() ? ")" : ": " + report["warnings"][0].get<std::string>().substr(0, 100) + "...)";
    }
    const ChildResult peer = run_child(
        {"/usr/bin/python3", o.peer_script, "--mesh", mesh_dir() + file, "--h", format_number(h), "--json", (dir / "peer.json").string()},
        dir / "peer.txt", o.timeout_seconds);
    json pj;
    if (std::ifstream in(dir / "peer.json"); in) pj = json::parse(in, nullptr, false);
    const std::string fem = peer.exit_code == 0 ? "solved" : pj.is_object() ? pj.value("error", std::string("failed")) : "failed";
    std::printf("  %-20s nlgeo: %s\n  %-20s FEM:   %s\n", file, said.c_str(), "", fem.c_str());
    fs::remove_all(dir / "out");
  }
}

void plot(const AccuracyBenchOptions& o) {
  const std::string script = (scripts_dir() / "plot_accuracy.py").string();
  if (std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") != 0) {
    std::printf("no plots: Debian's python3-matplotlib is not installed (apt-get install python3-matplotlib)\n");
    return;
  }
  const std::string command = "/usr/bin/python3 '" + script + "' '" + o.out + "'";
  std::fflush(stdout);
  if (std::system(command.c_str()) != 0) std::printf("the plot script failed: %s\n", command.c_str());
}

}  // namespace

std::vector<std::string> accuracy_methods() {
  std::vector<std::string> names;
  for (const Method& m : methods()) names.push_back(m.name);
  return names;
}

std::vector<std::string> accuracy_cases() {
  std::vector<std::string> names;
  for (const Case& c : cases()) names.push_back(c.name);
  return names;
}

int bench_accuracy(const AccuracyBenchOptions& given) {
  AccuracyBenchOptions o = given;
  if (o.nlgeo.empty()) o.nlgeo = fs::read_symlink("/proc/self/exe").string();
  if (o.peer_script.empty()) o.peer_script = (scripts_dir() / "peer_fem.py").string();
  if (o.peer && !peer_available())
    throw ParameterError(
        "bench accuracy --peer: the finite-element peer (DOLFINx, gmsh) is not installed; run `bash scripts/setup.sh peer`");
  std::vector<const Case*> run_cases;
  for (const std::string& n : o.cases.empty() ? accuracy_cases() : o.cases) run_cases.push_back(&named(cases(), n, "case"));
  std::vector<const Method*> run_methods;
  for (const std::string& n : o.methods.empty() ? accuracy_methods() : o.methods) run_methods.push_back(&named(methods(), n, "method"));
  fs::create_directories(o.out);
  std::vector<Record> records;
  for (const Case* c : run_cases) {
    const auto flux_star = flux_reference(*c);
    const std::vector<double> hs = o.quick ? std::vector<double>(c->h.begin(), c->h.begin() + 2) : c->h;
    for (const Method* m : run_methods)
      for (double ratio : m->ratio_sweep && !o.quick ? std::vector<double>{2.0, 3.0, 4.0} : std::vector<double>{3.0})
        for (double h : hs) print_record(records.emplace_back(run_nlgeo(o, *c, *m, h, ratio, o.threads, flux_star)));
    if (o.peer && !c->peer.empty())
      for (int degree : {1, 2})
        for (double h : hs) print_record(records.emplace_back(run_peer(o, *c, degree, degree == 1 ? h : 2.0 * h)));
  }
  if (o.scaling_points > 0.0) {
    const Case& ball = cases().front();
    const auto flux_star = flux_reference(ball);
    for (int threads : {1, 2})
      for (double n = 1e4; n <= o.scaling_points * 1.01; n *= std::sqrt(10.0)) {
        Record& r =
            records.emplace_back(run_nlgeo(o, ball, methods().front(), std::cbrt(std::numbers::pi / 6.0 / n), 3.0, threads, flux_star));
        r.scaling = true;
        print_record(r);
      }
  }
  write_records(records, o.out);
  write_time_to_error(records, fs::path(o.out) / "time_to_error.csv");
  print_peer_ratios(records);
  if (o.peer) dirty_meshes(o);
  std::printf("\nwrote %s/accuracy.csv, accuracy.json, time_to_error.csv\n", o.out.c_str());
  plot(o);
  const bool any = std::any_of(records.begin(), records.end(), [](const Record& r) { return r.ok; });
  return any ? 0 : 1;
}

}  // namespace nlgeo::app
