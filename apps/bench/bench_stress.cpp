#include "apps/bench/bench_stress.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/atomic_file.hpp>
#include <nlgeo/geometry/band_field.hpp>
#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/problem.hpp>
#include <nlgeo/nonlocal/solver.hpp>
#include <nlgeo/nonlocal/verification.hpp>

#include "apps/common/geometry_warnings.hpp"

namespace nlgeo::app {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using Vector = std::vector<double>;

// --- Rows, the time limit, the suite. -------------------------------------------------------------

/// One case: what it expects, what happened, the quantity watched and the bound theory gives it.
struct Row {
  std::string family, name, expected, outcome;
  bool pass = false;
  std::string watched;
  double value = 0.0, bound = 0.0;
  long iterations = 0;
  double error = -1.0;  // relative L2 against the exact solution, −1 when there is none
  double seconds = 0.0;
  std::string note;
};

/// Thrown by a case's progress hook at its deadline.
struct Timeout {
  std::string stage;
};

class Suite {
 public:
  explicit Suite(const StressOptions& options) : options_(options) {}
  bool quick() const { return options_.quick; }

  /// Runs one case under the time limit; a timeout, an error nobody expected or a non-finite
  /// number fails it. The row is printed as soon as it is known.
  void run(const std::string& family, const std::string& name, const std::function<void(Row&, const ProgressFn&)>& body) {
    Row row;
    row.family = family;
    row.name = name;
    const auto t0 = Clock::now();
    const auto deadline = t0 + std::chrono::duration<double>(options_.timeout_seconds);
    const ProgressFn hook = [deadline](const ProgressEvent& e) {
      if (Clock::now() > deadline) throw Timeout{std::string(e.stage)};
    };
    try {
      body(row, hook);
    } catch (const Timeout& t) {
      row.outcome = "timeout";
      row.pass = false;
      row.note = "stopped after " + format_number(options_.timeout_seconds) + " s in " + t.stage;
    } catch (const std::exception& e) {
      row.outcome = "error";
      row.pass = false;
      row.note = e.what();
    }
    row.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
    for (double v : {row.value, row.bound, row.error, row.seconds})
      if (!std::isfinite(v)) {
        row.pass = false;
        row.note += " [non-finite number in the row]";
      }
    print(row);
    rows_.push_back(row);
  }
  const std::vector<Row>& rows() const { return rows_; }

  static void print_header() {
    std::printf("%-12s %-34s %-22s %-22s %-22s %10s %10s %7s %9s %7s  %s\n", "family", "case", "expected", "outcome", "watched", "value",
                "bound", "iters", "error", "s", "pass");
  }

 private:
  static void print(const Row& r) {
    std::printf("%-12s %-34s %-22s %-22s %-22s %10.3g %10.3g %7ld %9.2e %7.2f  %s%s%s\n", r.family.c_str(), r.name.c_str(),
                r.expected.c_str(), r.outcome.c_str(), r.watched.c_str(), r.value, r.bound, r.iterations, r.error, r.seconds,
                r.pass ? "ok" : "FAIL", r.note.empty() ? "" : "  ", r.note.c_str());
    std::fflush(stdout);
  }
  StressOptions options_;
  std::vector<Row> rows_;
};

// --- Problems. ------------------------------------------------------------------------------------

const AnalyticShape& ball() {
  static const auto shape = make_ball({0.0, 0.0, 0.0}, 0.5);
  return *shape;
}

BoundaryCondition robin(double alpha, std::function<double(const Vec3&, const Vec3&, double)> ambient) {
  BoundaryCondition bc;
  bc.kind = BoundaryKind::robin;
  bc.alpha = alpha;
  bc.ambient = std::move(ambient);
  return bc;
}

BoundaryCondition flux(std::function<double(const Vec3&, const Vec3&, double)> g, bool constant = false) {
  BoundaryCondition bc;
  bc.kind = BoundaryKind::flux;
  bc.flux = std::move(g);
  bc.flux_is_constant = constant;
  return bc;
}

/// The manufactured Robin problem (α = 1, u∞ = u* + ∂ₙu*) with δ = ε = ratio·h.
ProblemSpec robin_spec(double h, double ratio) {
  ProblemSpec spec = manufactured_robin_spec(h);
  spec.horizon = spec.epsilon = ratio * h;
  return spec;
}

/// The pure Neumann problem's exact solution u* + x²: unlike u*, its source has a non-zero mean
/// (Δ = Δu* + 2), so the discrete data balance only to the quadrature error.
double neumann_u(const Vec3& x) { return manufactured_u(x) + x[0] * x[0]; }

/// g = ∂ₙ(u* + x²), f = −Δ(u* + x²): compatible in the continuum.
ProblemSpec neumann_spec(double h) {
  ProblemSpec spec = robin_spec(h, 3.0);
  spec.source = [](const Vec3& x, double) { return -manufactured_laplacian(x) - 2.0; };
  spec.boundary = {flux([](const Vec3& p, const Vec3& n, double) { return dot(manufactured_gradient(p), n) + 2.0 * p[0] * n[0]; })};
  return spec;
}

/// Insulated walls, no source: u_t = L u conserves mass exactly.
ProblemSpec insulated_spec(double h) {
  ProblemSpec spec;
  spec.spacing = h;
  spec.horizon = spec.epsilon = 3.0 * h;
  spec.boundary = {flux([](const Vec3&, const Vec3&, double) { return 0.0; }, true)};
  return spec;
}

SolverOptions solver(const ProgressFn& hook, bool spectrum = false) {
  SolverOptions o;
  o.progress = hook;
  o.estimate_spectrum = spectrum;
  return o;
}

/// A deterministic start with every mode in it: values in [−1, 1] from a hash of the index.
Vector noise(std::size_t n, double offset = 0.0) {
  Vector u(n);
  std::uint64_t x = 0x9E3779B97F4A7C15ull;
  for (std::size_t i = 0; i < n; ++i) {
    x ^= x << 13, x ^= x >> 7, x ^= x << 17;
    u[i] = offset + 2.0 * static_cast<double>(x >> 11) / 9007199254740992.0 - 1.0;
  }
  return u;
}

/// (Σ V u²)^½ over the free points: the norm in which −L is self-adjoint.
double volume_norm(const System& sys, const Vector& u) {
  double s = 0.0;
  for (std::size_t i = 0; i < u.size(); ++i)
    if (!sys.fixed[i]) s += sys.points.volume[i] * u[i] * u[i];
  return std::sqrt(s);
}

double relative_error(const System& sys, const Vector& u, const std::function<double(const Vec3&)>& exact = manufactured_u,
                      double shift = 0.0) {
  return error_norms(sys, u, exact, shift).l2_relative;
}

/// |sources + boundary fluxes| over their magnitudes (Σ V|w f| + Σ |flux|): 0 at a steady state,
/// up to the solver tolerance.
double imbalance(const System& sys, const Diagnostics& d) {
  double scale = 0.0;
  for (double f : d.region_flux) scale += std::abs(f);
  if (sys.spec.source)
    for (std::size_t i = 0; i < sys.size(); ++i)
      if (!sys.fixed[i])
        scale += sys.points.volume[i] * std::abs(sys.source_weight[i] * sys.spec.source(sys.points.nodes.position(i), 0.0));
  return scale > 0.0 ? std::abs(d.balance) / scale : std::abs(d.balance);
}

/// Every eigenvalue of −L (a small system: dense), ascending: L is self-adjoint in the V inner
/// product, so V^½ (−L) V^−½ is symmetric with the same spectrum.
Eigen::VectorXd operator_spectrum(const System& sys) {
  const SparseRowMatrix a = sys.op->assemble();
  const auto n = static_cast<Eigen::Index>(sys.size());
  if (n > 6000) throw ParameterError("operator_spectrum: " + std::to_string(n) + " points is too many for a dense eigensolve");
  Eigen::MatrixXd s = Eigen::MatrixXd::Zero(n, n);
  const auto& v = sys.points.volume;
  for (Eigen::Index i = 0; i < n; ++i)
    for (SparseRowMatrix::InnerIterator it(a, i); it; ++it)
      s(i, it.col()) = -it.value() * std::sqrt(v[static_cast<std::size_t>(i)] / v[static_cast<std::size_t>(it.col())]);
  const Eigen::MatrixXd sym = 0.5 * (s + s.transpose());
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(sym, Eigen::EigenvaluesOnly).eigenvalues();
}

/// The slope of log y against log x, least squares.
double fitted_slope(const std::vector<double>& x, const std::vector<double>& y) {
  double mx = 0.0, my = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) mx += std::log(x[i]) / x.size(), my += std::log(y[i]) / y.size();
  double sxy = 0.0, sxx = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxy += (std::log(x[i]) - mx) * (std::log(y[i]) - my);
    sxx += (std::log(x[i]) - mx) * (std::log(x[i]) - mx);
  }
  return sxx > 0.0 ? sxy / sxx : 0.0;
}

std::string fixed(double v, int digits = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

/// Runs `body` and records a refusal: the library must throw a ParameterError with a message.
template <class F>
void expect_refusal(Row& row, F&& body) {
  row.expected = "refused";
  try {
    body();
    row.outcome = "accepted";
    row.pass = false;
  } catch (const ParameterError& e) {
    row.outcome = "refused";
    row.note = e.what();
    row.pass = !row.note.empty();
  }
}

// --- Families. ------------------------------------------------------------------------------------

/// Explicit Euler across its bound: refused above it without force; with force, stable exactly
/// when dt λ_max < 2 for the measured (dense) λ_max, and otherwise caught as a blow-up.
void explicit_dt(Suite& suite) {
  const double h = suite.quick() ? 1.0 / 8 : 1.0 / 12;
  const System sys = build_system(analytic_domain(ball()), insulated_spec(h));
  const double lambda_max = operator_spectrum(sys).maxCoeff();
  const double limit = explicit_dt_limit(sys), critical = 2.0 / lambda_max;
  for (const bool lanczos : {false, true})
    suite.run("explicit-dt", std::string(lanczos ? "Lanczos" : "Gershgorin") + " limit / (2/lambda_max)", [&](Row& r, const ProgressFn&) {
      r.expected = lanczos ? "in [0.95, 1]" : "<= 1 (guaranteed)";
      r.watched = "limit/critical";
      r.value = (lanczos ? limit : 2.0 / sys.op->row_sum_bound()) / critical;
      r.bound = 1.0;
      r.outcome = fixed(r.value) + " of critical";
      r.pass = r.value <= 1.0 + 1e-12 && r.value >= (lanczos ? 0.95 : 0.25);
      r.note = std::to_string(sys.size()) + " points, lambda_max " + fixed(lambda_max, 6) + " (dense eigensolve)";
    });
  for (double f : {0.5, 0.9, 0.99, 1.01, 1.1, 2.0}) {
    const double dt = f * limit;
    if (f > 1.0)
      suite.run("explicit-dt", "dt = " + fixed(f) + " x limit, unforced", [&](Row& r, const ProgressFn& hook) {
        Vector u = noise(sys.size());
        r.watched = "dt/limit", r.value = f, r.bound = 1.0;
        expect_refusal(r, [&] { solve_transient(sys, u, {.dt = dt, .t_end = 10 * dt, .observer = {}, .progress = hook}); });
      });
    suite.run("explicit-dt", "dt = " + fixed(f) + " x limit, forced", [&](Row& r, const ProgressFn& hook) {
      const double growth = std::abs(1.0 - dt * lambda_max);
      const bool stable = dt * lambda_max < 2.0;
      // Enough steps for the top mode, 1/√n of the start, to pass the detector's 1e10.
      const long steps = stable ? (suite.quick() ? 300 : 2000) : std::min(200000L, static_cast<long>(std::ceil(12.0 / std::log10(growth))));
      Vector u = noise(sys.size());
      const double norm0 = volume_norm(sys, u);
      double worst = 0.0;
      long last = 0;
      TransientOptions o{
          .dt = dt, .t_end = static_cast<double>(steps) * dt, .force = true, .output_every = 1, .observer = {}, .progress = hook};
      o.observer = [&](long step, double, const Vector& w) { worst = std::max(worst, volume_norm(sys, w) / norm0), last = step; };
      r.expected = stable ? "stable" : "blow-up detected";
      r.watched = "growth/step |1-dt lam|", r.value = growth, r.bound = 1.0;
      try {
        solve_transient(sys, u, o);
        r.outcome = "stable, " + std::to_string(steps) + " steps";
        r.pass = stable && worst <= 1.0 + 1e-12;
        r.note = "max ||u||_V / ||u0||_V = " + fixed(worst, 6);
      } catch (const ConvergenceError& e) {
        r.outcome = "detected at step " + std::to_string(last + 1);
        r.pass = !stable;
        r.note = e.what();
      }
      r.iterations = last;
    });
  }
}

/// Long runs: 10⁵ explicit steps conserve mass to round-off; implicit Euler at 10³ × the explicit
/// limit keeps the maximum principle; Crank–Nicolson there stays bounded in the V norm, and its
/// overshoot on a discontinuous start is measured.
void long_run(Suite& suite) {
  const double h = suite.quick() ? 1.0 / 8 : 1.0 / 12;
  const System sys = build_system(analytic_domain(ball()), insulated_spec(h));
  const long steps = suite.quick() ? 10000 : 100000;
  suite.run("long-run", std::to_string(steps) + " explicit steps, insulated", [&](Row& r, const ProgressFn& hook) {
    Vector u = noise(sys.size(), 1.0);
    const double dt = 0.9 * explicit_dt_limit(sys);
    const TransientReport rep =
        solve_transient(sys, u, {.dt = dt, .t_end = static_cast<double>(steps) * dt, .observer = {}, .progress = hook});
    r.expected = "mass drift ~ round-off";
    r.watched = "|dm|/m";
    r.value = std::abs(rep.mass_final - rep.mass_initial) / std::abs(rep.mass_initial);
    // Each step adds Σ V dt (L u)_i, zero up to a few ulps of the mass: a random walk of steps.
    r.bound = 16.0 * std::numeric_limits<double>::epsilon() * std::sqrt(static_cast<double>(steps)) * 10.0;
    r.iterations = rep.steps;
    r.outcome = "drift " + fixed(r.value, 2);
    r.pass = r.value <= r.bound && rep.steps == steps;
  });
  // A discontinuous start off the middle: 1 on x < −¼, 0 elsewhere (mean ≈ 0.16). CN at a large dt
  // reflects every mode about the mean (amplification → −1), so it undershoots towards 2·mean − 1.
  Vector step(sys.size());
  for (std::size_t i = 0; i < sys.size(); ++i) step[i] = sys.points.nodes.position(i)[0] < -0.25 ? 1.0 : 0.0;
  for (TimeScheme scheme : {TimeScheme::implicit_euler, TimeScheme::crank_nicolson})
    for (double factor : {10.0, 1000.0}) {
      const double dt = factor * explicit_dt_limit(sys);
      suite.run("long-run", to_string(scheme) + ", dt = " + fixed(factor) + " x explicit limit", [&](Row& r, const ProgressFn& hook) {
        Vector u = step;
        const double norm0 = volume_norm(sys, u);
        double lo = 0.0, hi = 1.0, worst = 0.0;
        TransientOptions o{.scheme = scheme, .dt = dt, .t_end = 50 * dt, .output_every = 1, .observer = {}, .progress = hook};
        o.linear.progress = hook;
        o.observer = [&](long, double, const Vector& w) {
          for (double v : w) lo = std::min(lo, v), hi = std::max(hi, v);
          worst = std::max(worst, volume_norm(sys, w) / norm0);
        };
        const TransientReport rep = solve_transient(sys, u, o);
        r.iterations = rep.linear_iterations;
        const double overshoot = std::max(hi - 1.0, -lo);
        // The CG tolerance (1e-10 relative) is the only slack either bound has.
        if (scheme == TimeScheme::implicit_euler) {
          r.expected = "max principle";
          r.watched = "overshoot";
          r.value = overshoot;
          r.bound = 1e-8;
          r.pass = overshoot <= r.bound && worst <= 1.0 + 1e-8;
        } else {
          r.expected = "||u||_V non-increasing";
          r.watched = "max ||u||_V/||u0||_V";
          r.value = worst;
          r.bound = 1.0 + 1e-8;
          r.pass = worst <= r.bound;
          r.note = "overshoot on the step start " + fixed(overshoot) + " (CN damps a mode only by |1 - x/2|/|1 + x/2|, x = dt lambda)";
        }
        r.outcome = "bounded, 50 steps";
      });
    }
}

/// One steady manufactured Robin solve on the ball: converged, its error and CG's spectrum.
void steady_robin_row(Row& r, const ProgressFn& hook, const ProblemSpec& spec, double error_bound,
                      PreconditionerChoice preconditioner = SolverOptions{}.preconditioner) {
  const System sys = build_system(analytic_domain(ball()), spec, hook);
  SolverOptions options = solver(hook, true);
  options.preconditioner = preconditioner;
  const Solution sol = solve_steady(sys, options);
  r.iterations = sol.report.iterations;
  r.error = relative_error(sys, sol.u);
  r.watched = "condition (Lanczos)";
  r.value = sol.report.spectrum.condition;
  r.bound = 0.0;
  r.outcome = sol.report.converged ? "converged" : "not converged";
  r.expected = "converged, err < " + fixed(error_bound, 2);
  r.pass = sol.report.converged && r.error < error_bound;
  r.note = std::to_string(sys.size()) + " points, residual " + fixed(sol.report.residual, 2);
}

/// δ/h from 1 to 8 at one h: δ = h leaves no neighbours inside the horizon (refused), every other
/// ratio converges.
void horizon(Suite& suite) {
  const double h = suite.quick() ? 1.0 / 12 : 1.0 / 24;
  const std::vector<double> ratios = suite.quick() ? std::vector<double>{1, 1.5, 2, 4} : std::vector<double>{1, 1.5, 2, 3, 4, 6, 8};
  for (double c : ratios)
    suite.run("horizon", "delta = " + fixed(c) + "h, h = 1/" + fixed(1.0 / h), [&](Row& r, const ProgressFn& hook) {
      if (c > 1.0) return steady_robin_row(r, hook, robin_spec(h, c), 0.05);
      r.watched = "delta/h", r.value = c, r.bound = 1.0;
      expect_refusal(r, [&] { build_system(analytic_domain(ball()), robin_spec(h, c), hook); });
    });
}

/// ε from 2h to a quarter of the part, for the formulations that read it: DDM's phase field and
/// the paper's kernel layer: converged at every width; the kernel layer's error grows with ε.
void epsilon(Suite& suite) {
  const double h = suite.quick() ? 1.0 / 12 : 1.0 / 24;
  std::vector<double> widths{2 * h, 4 * h, 0.125, 0.25};
  if (suite.quick()) widths = {2 * h, 0.25};
  std::sort(widths.begin(), widths.end());
  for (const char* method : {"ddm", "kernel-layer"}) {
    std::vector<double> errors;
    for (double eps : widths)
      suite.run("epsilon", std::string(method) + ", eps = " + fixed(eps / h) + "h", [&](Row& r, const ProgressFn& hook) {
        ProblemSpec spec = robin_spec(h, 3.0);
        spec.epsilon = eps;
        if (std::string(method) == "ddm")
          spec.formulation = Formulation::ddm;
        else
          spec.layer = LayerChoice::kernel, spec.cut_cells = false;
        steady_robin_row(r, hook, spec, 0.5);
        errors.push_back(r.error);
        r.note += ", eps/part " + fixed(eps);
      });
    // The kernel layer's error is O(ε) (the paper's eq. 11); DDM's at these h is dominated by δ and h.
    if (std::string(method) == "ddm") continue;
    suite.run("epsilon", std::string(method) + ", error against eps", [&](Row& r, const ProgressFn&) {
      r.expected = "grows with eps (O(eps))";
      r.watched = "d log err / d log eps";
      r.value = errors.size() == widths.size() ? fitted_slope(widths, errors) : 0.0;
      r.bound = 1.0;
      r.outcome = "slope " + fixed(r.value);
      r.pass = errors.size() == widths.size() && r.value > 0.2;
    });
  }
}

/// Every kernel, the sign-changing one near its limit α → 5/3 too: the exact spectrum of −L on a
/// small ball (one zero eigenvalue, the rest positive: semi-definite) and a Robin solve.
void kernels(Suite& suite) {
  const double h_small = 1.0 / 8, h = suite.quick() ? 1.0 / 12 : 1.0 / 16;
  struct K {
    const char* name;
    double alpha;
  };
  for (K k : {K{"constant", 0}, K{"linear", 0}, K{"gaussian", 0}, K{"quintic", 0}, K{"sign-changing", 1.25}, K{"sign-changing", 1.6}}) {
    const std::string label = std::string(k.name) + (k.alpha > 0 ? " alpha " + fixed(k.alpha) : "");
    suite.run("kernels", label + ", spectrum of -L", [&](Row& r, const ProgressFn& hook) {
      ProblemSpec spec = insulated_spec(h_small);
      spec.kernel = k.name;
      if (k.alpha > 0) spec.kernel_options.sign_change_alpha = k.alpha;
      const System sys = build_system(analytic_domain(ball()), spec, hook);
      const Eigen::VectorXd lambda = operator_spectrum(sys);
      const double top = lambda.maxCoeff(), scale = std::numeric_limits<double>::epsilon() * top * 100.0;
      r.expected = "one 0, rest > 0";
      r.watched = "lambda_2/lambda_max";
      r.value = lambda(1) / top;
      r.bound = 0.0;
      r.pass = std::abs(lambda(0)) <= scale && lambda(1) > scale;
      r.outcome = r.pass ? "semi-definite" : "indefinite";
      r.note = "lambda_min " + fixed(lambda(0), 2) + ", lambda_2 " + fixed(lambda(1), 4) + ", lambda_max " + fixed(top, 4) + ", " +
               std::to_string(sys.size()) + " points";
    });
    suite.run("kernels", label + ", Robin solve", [&](Row& r, const ProgressFn& hook) {
      ProblemSpec spec = robin_spec(h, 3.0);
      spec.kernel = k.name;
      if (k.alpha > 0) spec.kernel_options.sign_change_alpha = k.alpha;
      steady_robin_row(r, hook, spec, 0.02);
    });
  }
}

/// κ contrast 1 … 10⁶, smooth (κ = K^(x + ½), with its manufactured source and fixed values) and layered
/// (K on the slabs sin 4πx > 0, 1 elsewhere: no exact solution, the balance is watched).
ProblemSpec contrast_spec(double h, double big, bool layered, bool robin_data = false) {
  const double lk = std::log(big);
  ProblemSpec spec = robin_spec(h, 3.0);
  if (layered) {
    spec.kappa = [big](const Vec3& x) { return std::sin(4.0 * std::numbers::pi * x[0]) > 0.0 ? big : 1.0; };
    spec.boundary = {robin(1.0, [](const Vec3& p, const Vec3&, double) { return p[0]; })};
    spec.source = [](const Vec3&, double) { return 1.0; };
    return spec;
  }
  auto kappa = [lk](const Vec3& x) { return std::exp(lk * (x[0] + 0.5)); };
  spec.kappa = kappa;
  spec.source = [kappa, lk](const Vec3& x, double) { return -kappa(x) * (manufactured_laplacian(x) + lk * manufactured_gradient(x)[0]); };
  if (robin_data) {  // κ ∂u/∂n = −(u − u∞)
    spec.boundary = {robin(
        1.0, [kappa](const Vec3& p, const Vec3& n, double) { return manufactured_u(p) + kappa(p) * dot(manufactured_gradient(p), n); })};
    return spec;
  }
  // Fixed values: a Robin α = 1 against κ up to K makes the problem nearly pure Neumann at the
  // conducting end, and amplifies the flux quadrature's O(h²) by K |∇u| / α in the solution.
  BoundaryCondition value;
  value.kind = BoundaryKind::value;
  value.value = [](const Vec3& x, const Vec3&, double) { return manufactured_u(x); };
  spec.boundary = {value};
  return spec;
}

/// The smooth case at h and h/2: second order once δ |∇ ln κ| is small (the nonlocal operator's
/// O(δ²) error carries κ's derivatives), the layered one at h: converged and balanced. Both
/// report the CG iterations against contrast 1.
void contrast(Suite& suite) {
  const double h = suite.quick() ? 1.0 / 12 : 1.0 / 20;
  std::vector<double> contrasts{1, 1e2, 1e3, 1e4, 1e6};
  if (suite.quick()) contrasts = {1, 1e3, 1e6};
  for (const bool layered : {false, true}) {
    long base_iterations = 0;
    for (double big : contrasts)
      suite.run("contrast", std::string(layered ? "layered" : "smooth") + " kappa, contrast " + fixed(big, 1),
                [&](Row& r, const ProgressFn& hook) {
                  double coarse_error = 0.0;
                  const std::vector<double> spacings = layered ? std::vector<double>{h} : std::vector<double>{h, h / 2};
                  for (double hh : spacings) {
                    const System sys = build_system(analytic_domain(ball()), contrast_spec(hh, big, layered), hook);
                    const Solution sol = solve_steady(sys, solver(hook));
                    if (hh == h && base_iterations == 0) base_iterations = sol.report.iterations;
                    if (hh == h) r.iterations = sol.report.iterations;
                    coarse_error = r.error;
                    r.error = layered ? -1.0 : relative_error(sys, sol.u);
                    r.value = std::max(hh == h ? 0.0 : r.value, imbalance(sys, diagnose(sys, sol.u, 0.0)));
                    r.outcome = sol.report.converged ? "converged" : "not converged";
                    if (!sol.report.converged) break;
                  }
                  r.watched = "|balance|/scale";
                  r.bound = 1e-8;
                  const double variation = 3.0 * h / 2 * std::log(big);  // δ |∇ ln κ| at h/2
                  const double order = layered ? 0.0 : std::log2(coarse_error / r.error);
                  r.expected = layered ? "converged, balanced" : variation <= 1.0 ? "2nd order in h" : "error falls with h";
                  r.pass = r.outcome == "converged" && r.value <= r.bound && (layered || order >= (variation <= 1.0 ? 1.5 : 0.5));
                  r.note =
                      "iterations x" + fixed(static_cast<double>(r.iterations) / static_cast<double>(base_iterations)) + " of contrast 1" +
                      (layered ? "" : ", order " + fixed(order) + " (h to h/2), delta |grad ln kappa| " + fixed(variation) + " at h/2");
                });
  }
  // The same smooth κ with Robin data α = 1: still second order, but the constant grows with K.
  suite.run("contrast", "smooth kappa, Robin alpha = 1, contrast 1e3", [&](Row& r, const ProgressFn& hook) {
    std::vector<double> errors;
    for (double hh : {h, h / 2}) {
      const System sys = build_system(analytic_domain(ball()), contrast_spec(hh, 1e3, false, true), hook);
      const Solution sol = solve_steady(sys, solver(hook));
      errors.push_back(relative_error(sys, sol.u));
      r.iterations = sol.report.iterations;
    }
    r.error = errors.back();
    r.expected = "2nd order in h";
    r.watched = "order (h to h/2)";
    r.value = std::log2(errors[0] / errors[1]);
    r.bound = 2.0;
    r.outcome = "order " + fixed(r.value);
    r.pass = r.value >= 1.5;
    r.note =
        "kappa up to 1e3 against alpha = 1: nearly pure Neumann at the conducting end, the flux quadrature error is amplified "
        "by K |grad u| / alpha";
  });
}

/// Two balls a gap apart: Γ's two sheets face each other across the outside. Region 0 (x < 0)
/// has u∞ = 1, region 1 has u∞ = 0, no source: u = 1 and u = 0 exactly, whatever the gap.
class TwoBalls final : public DistanceField {
 public:
  TwoBalls(double radius, double gap) : a_(make_ball({-radius - gap / 2, 0, 0}, radius)), b_(make_ball({radius + gap / 2, 0, 0}, radius)) {}
  SurfacePoint query(const Vec3& x) const override {
    const SurfacePoint p = a_->query(x), q = b_->query(x);
    if (p.s <= q.s) return p;
    SurfacePoint out = q;
    out.region = 1;
    return out;
  }
  BoundingBox bounds() const {
    BoundingBox box = a_->bounds();
    box.max = b_->bounds().max;
    return box;
  }

 private:
  std::unique_ptr<AnalyticShape> a_, b_;
};

/// Two balls of radius 0.3 a gap apart at spacing h, δ = 3h: the largest |u − u*| of the analytic
/// problem, and whether the solve job's gap check (on the distance band of their tessellation)
/// warns, with the width it finds. Bridged (δ > gap): the error is the bridging's effect and the
/// warning must be given; resolved: u is exact and no warning.
void two_balls_row(Row& r, const ProgressFn& hook, double gap, double h) {
  const double radius = 0.3, delta = 3.0 * h;
  const TwoBalls field(radius, gap);
  Domain dom;
  dom.field = &field;
  dom.bounds = field.bounds();
  ProblemSpec spec = robin_spec(h, 3.0);
  spec.source = {};
  spec.boundary = {robin(1.0, [](const Vec3&, const Vec3&, double) { return 1.0; }),
                   robin(1.0, [](const Vec3&, const Vec3&, double) { return 0.0; })};
  const System sys = build_system(dom, spec, hook);
  const Solution sol = solve_steady(sys, solver(hook));
  double worst = 0.0;
  for (std::size_t i = 0; i < sys.size(); ++i)
    if (sys.inside[i]) worst = std::max(worst, std::abs(sol.u[i] - (sys.points.nodes.position(i)[0] < 0.0 ? 1.0 : 0.0)));
  TriangleMesh mesh = tessellate_ball({-radius - gap / 2, 0, 0}, radius, 4);
  const TriangleMesh other = tessellate_ball({radius + gap / 2, 0, 0}, radius, 4);
  const int offset = static_cast<int>(mesh.vertices.size());
  mesh.vertices.insert(mesh.vertices.end(), other.vertices.begin(), other.vertices.end());
  for (auto t : other.triangles) mesh.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  mesh.triangle_region.assign(mesh.triangles.size(), 0);
  const DistanceBand band = build_distance_band(mesh, {.voxel = h, .half_width = delta + 2.0 * h}, nullptr, hook);
  const ThinFeature found = thinnest_feature(band, 0.5 * delta, FeatureSide::outside);
  const bool warned = gap_warning(found, delta, h, {.widths = "delta", .spacing = "h", .ratio = {}, .measured = {}}).has_value();
  const bool bridged = gap < delta;
  r.iterations = sol.report.iterations;
  r.watched = "max |u - u*|";
  r.value = worst;
  r.bound = bridged ? 0.0 : 1e-8;
  r.expected = bridged ? "bridged, warned" : "exact, no warning";
  r.outcome = std::string(sol.report.converged ? "converged" : "not converged") + (warned ? ", warned" : ", no warning");
  const bool width_right = std::abs(2.0 * found.half_thickness - gap) <= 2.0 * h;
  r.pass = sol.report.converged && (bridged ? warned && width_right : !warned && worst <= r.bound);
  r.note = "gap/delta " + fixed(gap / delta) + (found.nodes > 0 ? ", gap found " + fixed(2.0 * found.half_thickness) : "");
}

/// Thin walls, nearly touching surfaces, very coarse and very fine grids.
void geometry(Suite& suite) {
  suite.run("geometry", "wall 0.05 thick, delta = 0.094", [&](Row& r, const ProgressFn& hook) {
    const auto plate = make_box({-0.5, -0.5, -0.025}, {0.5, 0.5, 0.025});
    r.watched = "wall/delta", r.value = 0.05 / (3.0 / 32), r.bound = 2.0;
    expect_refusal(r, [&] { build_system(analytic_domain(*plate), robin_spec(1.0 / 32, 3.0), hook); });
  });
  // Nearly touching: bridged when the gap is narrower than δ (diagnosed), exact when it is not.
  for (auto [gap, h] : suite.quick() ? std::vector<std::pair<double, double>>{{0.05, 1.0 / 24}, {0.1, 1.0 / 40}}
                                     : std::vector<std::pair<double, double>>{{0.02, 1.0 / 32}, {0.05, 1.0 / 32}, {0.05, 1.0 / 64}})
    suite.run("geometry", "balls " + fixed(gap) + " apart, delta = " + fixed(3.0 * h, 2),
              [&](Row& r, const ProgressFn& hook) { two_balls_row(r, hook, gap, h); });
  suite.run("geometry", "coarse: h = 0.2, delta = 3h", [&](Row& r, const ProgressFn& hook) {
    r.watched = "delta/inradius", r.value = 0.6 / 0.5, r.bound = 1.0;
    expect_refusal(r, [&] { build_system(analytic_domain(ball()), robin_spec(0.2, 3.0), hook); });
  });
  suite.run("geometry", "coarse: h = 1/8, delta = 2h",
            [&](Row& r, const ProgressFn& hook) { steady_robin_row(r, hook, robin_spec(1.0 / 8, 2.0), 0.05); });
  if (!suite.quick())
    suite.run("geometry", "fine: 1e6 points, delta = 3h", [&](Row& r, const ProgressFn& hook) {
      const double h = std::cbrt(4.0 / 3.0 * std::numbers::pi * 0.125 / 1e6);
      steady_robin_row(r, hook, robin_spec(h, 3.0), 1e-3);
    });
}

/// Pure Neumann data: compatible (the manufactured flux) and incompatible (g = 1, f = 0), with and
/// without the solvability correction of eq. (22b). Uncorrected, the solver must refuse exactly
/// the data whose discrete sum is not zero (to 1e-10 of its magnitude).
void neumann(Suite& suite) {
  const double h = suite.quick() ? 1.0 / 12 : 1.0 / 24;
  for (const bool compatible : {true, false})
    for (const bool correction : {true, false})
      suite.run("neumann", std::string(compatible ? "compatible" : "incompatible") + (correction ? ", corrected" : ", uncorrected"),
                [&](Row& r, const ProgressFn& hook) {
                  ProblemSpec spec = neumann_spec(h);
                  spec.neumann_correction = correction;
                  if (!compatible) {
                    spec.source = {};
                    spec.boundary = {flux([](const Vec3&, const Vec3&, double) { return 1.0; }, true)};
                  }
                  const System sys = build_system(analytic_domain(ball()), spec, hook);
                  const double discrete = imbalance(sys, diagnose(sys, Vector(sys.size(), 0.0), 0.0));
                  r.note = "discrete data sum to " + fixed(discrete, 2) + " of their magnitude";
                  if (!correction && discrete > 1e-10) {
                    r.watched = "data sum / magnitude", r.value = discrete, r.bound = 1e-10;
                    expect_refusal(r, [&] { solve_steady(sys, solver(hook)); });
                    return;
                  }
                  const Solution sol = solve_steady(sys, solver(hook));
                  r.iterations = sol.report.iterations;
                  r.watched = "c (eq. 22b)";
                  r.value = sol.report.neumann_c;
                  r.outcome = sol.report.converged ? "converged" : "not converged";
                  if (compatible) {
                    r.error = relative_error(sys, sol.u, neumann_u, mean_difference(sys, sol.u, neumann_u));
                    r.expected = "converged, err < 0.01";
                    r.pass = sol.report.converged && r.error < 0.01;
                  } else {  // the whole flux is removed: c = 1 up to round-off, u constant
                    r.expected = "converged, c = 1";
                    r.bound = 1.0;
                    r.pass = sol.report.converged && std::abs(r.value - 1.0) < 1e-10;
                  }
                });
}

/// Condition numbers of the preconditioned system from CG's Lanczos coefficients, against δ at
/// fixed h and against h at fixed δ/h: with Jacobi they grow as δ⁻², with the multigrid cycle
/// they stay bounded (its iterations do not grow with 1/h).
void condition(Suite& suite) {
  struct Series {
    std::string name;
    std::vector<std::pair<double, double>> h_ratio;
  };
  std::vector<Series> series;
  if (suite.quick()) {
    series.push_back({"h, delta = 3h", {{1.0 / 8, 3}, {1.0 / 12, 3}, {1.0 / 16, 3}}});
  } else {
    series.push_back({"h, delta = 3h", {{1.0 / 12, 3}, {1.0 / 16, 3}, {1.0 / 24, 3}, {1.0 / 32, 3}}});
    series.push_back({"delta, h = 1/32", {{1.0 / 32, 2}, {1.0 / 32, 3}, {1.0 / 32, 4}, {1.0 / 32, 6}}});
  }
  for (const PreconditionerChoice choice : {PreconditionerChoice::jacobi, PreconditionerChoice::multigrid})
    for (const Series& s : series) {
      const std::string name = to_string(choice);
      std::vector<double> deltas, conditions;
      for (auto [h, c] : s.h_ratio)
        suite.run("condition", name + ", delta = " + fixed(c) + "h, h = 1/" + fixed(1.0 / h), [&](Row& r, const ProgressFn& hook) {
          steady_robin_row(r, hook, robin_spec(h, c), 0.05, choice);
          deltas.push_back(c * h);
          conditions.push_back(r.value);
        });
      const bool jacobi = choice == PreconditionerChoice::jacobi;
      suite.run("condition", name + ", slope against " + s.name, [&](Row& r, const ProgressFn&) {
        r.expected = jacobi ? "slope -2 (delta^-2)" : "bounded (slope ~ 0)";
        r.watched = "d log cond / d log delta";
        r.value = deltas.size() >= 2 ? fitted_slope(deltas, conditions) : 0.0;
        r.bound = jacobi ? -2.0 : 0.0;
        r.outcome = "slope " + fixed(r.value) + ", largest " + fixed(*std::max_element(conditions.begin(), conditions.end()));
        r.pass = deltas.size() == s.h_ratio.size() && std::abs(r.value - r.bound) < 0.5;
      });
    }
}

struct Family {
  const char* name;
  void (*run)(Suite&);
};

const std::vector<Family>& families() {
  static const std::vector<Family> all{{"explicit-dt", explicit_dt}, {"long-run", long_run}, {"horizon", horizon},
                                       {"epsilon", epsilon},         {"kernels", kernels},   {"contrast", contrast},
                                       {"geometry", geometry},       {"neumann", neumann},   {"condition", condition}};
  return all;
}

void write_outputs(const std::vector<Row>& rows, const fs::path& dir) {
  fs::create_directories(dir);
  auto quote = [](const std::string& s) {
    std::string q = "\"";
    for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
    return q + "\"";
  };
  AtomicFile csv(dir / "stress.csv");
  csv.stream() << "family,case,expected,outcome,pass,watched,value,bound,iterations,relative_l2,seconds,note\n";
  csv.stream().precision(10);
  nlohmann::json json = nlohmann::json::array();
  for (const Row& r : rows) {
    csv.stream() << quote(r.family) << ',' << quote(r.name) << ',' << quote(r.expected) << ',' << quote(r.outcome) << ','
                 << (r.pass ? 1 : 0) << ',' << quote(r.watched) << ',' << r.value << ',' << r.bound << ',' << r.iterations << ',' << r.error
                 << ',' << r.seconds << ',' << quote(r.note) << '\n';
    json.push_back({{"family", r.family},
                    {"case", r.name},
                    {"expected", r.expected},
                    {"outcome", r.outcome},
                    {"pass", r.pass},
                    {"watched", r.watched},
                    {"value", r.value},
                    {"bound", r.bound},
                    {"iterations", r.iterations},
                    {"relative_l2", r.error},
                    {"seconds", r.seconds},
                    {"note", r.note}});
  }
  csv.commit();
  AtomicFile js(dir / "stress.json");
  js.stream() << json.dump(1) << '\n';
  js.commit();
}

}  // namespace

std::vector<std::string> stress_families() {
  std::vector<std::string> names;
  for (const Family& f : families()) names.push_back(f.name);
  return names;
}

int bench_stress(const StressOptions& options) {
  const std::vector<std::string> valid = stress_families();
  for (const std::string& name : options.families)
    if (std::find(valid.begin(), valid.end(), name) == valid.end()) {
      std::string list;
      for (const std::string& v : valid) list += (list.empty() ? "" : ", ") + v;
      throw ParameterError("bench stress: unknown family '" + name + "'; valid: " + list);
    }
  if (!(options.timeout_seconds > 0.0)) throw ParameterError("bench stress: --timeout must be positive");
  std::printf("nlgeo bench stress%s: %s, every case stopped after %g s\n", options.quick ? " --quick" : "",
              options.families.empty() ? "all families" : "the families asked for", options.timeout_seconds);
  Suite suite(options);
  Suite::print_header();
  for (const Family& f : families())
    if (options.families.empty() || std::find(options.families.begin(), options.families.end(), f.name) != options.families.end())
      f.run(suite);
  const auto& rows = suite.rows();
  const auto failed = std::count_if(rows.begin(), rows.end(), [](const Row& r) { return !r.pass; });
  write_outputs(rows, options.out);
  std::printf("%zu cases, %ld failed; %s/stress.csv and stress.json written\n", rows.size(), static_cast<long>(failed),
              options.out.c_str());
  return failed == 0 ? 0 : 1;
}

}  // namespace nlgeo::app
