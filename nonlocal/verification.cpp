#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/mesh_faces.hpp>
#include <nlgeo/geometry/mesh_io.hpp>
#include <nlgeo/geometry/smooth_normals.hpp>
#include <nlgeo/geometry/smooth_surface.hpp>
#include <nlgeo/nonlocal/solver.hpp>
#include <nlgeo/nonlocal/verification.hpp>

namespace nlgeo {

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

VerifyRecord base_record(const std::string& example, const System& sys, const std::string& reference, const std::string& variant) {
  VerifyRecord r;
  r.example = example;
  r.formulation = to_string(sys.spec.formulation);
  r.reference = reference;
  r.variant = variant;
  r.dimension = sys.dimension;
  r.epsilon = sys.epsilon;
  r.delta = sys.spec.horizon;
  r.h = sys.spec.spacing;
  r.moment_correction = sys.spec.moment_correction;
  r.points = sys.size();
  return r;
}

void set_norms(VerifyRecord& r, const ErrorNorms& e) {
  r.l1 = e.l1;
  r.l2 = e.l2;
  r.linf = e.linf;
}

}  // namespace

double manufactured_u(const Vec3& x) { return std::sin(2.0 * x[0]) + x[2] * std::cos(3.0 * x[1]) + x[0] * x[1]; }

Vec3 manufactured_gradient(const Vec3& x) {
  return {2.0 * std::cos(2.0 * x[0]) + x[1], -3.0 * x[2] * std::sin(3.0 * x[1]) + x[0], std::cos(3.0 * x[1])};
}

double manufactured_laplacian(const Vec3& x) { return -4.0 * std::sin(2.0 * x[0]) - 9.0 * x[2] * std::cos(3.0 * x[1]); }

void fill_orders(std::vector<VerifyRecord>& records) {
  for (std::size_t i = 0; i < records.size(); ++i) {
    VerifyRecord& r = records[i];
    for (std::size_t j = i; j-- > 0;) {
      const VerifyRecord& p = records[j];
      if (p.example != r.example || p.formulation != r.formulation || p.reference != r.reference || p.variant != r.variant ||
          p.moment_correction != r.moment_correction || p.delta == r.delta)
        continue;
      // Orders in the model parameter δ (= ε, or ∝ ε): h ∝ δ in every series except Example 2's
      // "-refined" ones, where h ∝ δ².
      const double ratio = std::log(p.delta / r.delta);
      auto order = [&](double a, double b) { return (a > 0.0 && b > 0.0) ? std::log(a / b) / ratio : 0.0; };
      r.order_l1 = order(p.l1, r.l1);
      r.order_l2 = order(p.l2, r.l2);
      r.order_linf = order(p.linf, r.linf);
      break;
    }
  }
}

std::vector<VerifyRecord> verify_example1(const std::vector<double>& epsilons, double delta_over_eps, double h_over_delta) {
  std::vector<VerifyRecord> out;
  const auto shape = make_interval(0.0, 1.0);
  const Domain dom = analytic_domain(*shape);
  for (const std::string name : {"vc-local", "ddm", "csr-sph"}) {
    for (double eps : epsilons) {
      const auto t0 = std::chrono::steady_clock::now();
      ProblemSpec spec;
      spec.formulation = parse_formulation(name);
      spec.horizon = eps * delta_over_eps;
      spec.spacing = spec.horizon * h_over_delta;
      spec.epsilon = eps;
      spec.layer = LayerChoice::kernel;
      spec.layer_kernel = LayerKernel::constant;
      spec.sigma = 1.0;
      spec.source_weight_phase = false;  // Example 1's DDM: −(φ u')' = 2 − |φ'|
      spec.source = [](const Vec3&, double) { return 2.0; };
      BoundaryCondition bc;
      bc.kind = BoundaryKind::flux;
      bc.flux = [](const Vec3&, const Vec3&, double) { return -1.0; };  // ∂u/∂n = −1 at both ends
      bc.flux_is_constant = true;
      spec.boundary = {bc};
      double layer_depth = eps;
      if (spec.formulation == Formulation::csr_sph) {  // Gaussian W of width ε cut at 3ε (the paper's)
        spec.kernel = "gaussian";
        spec.epsilon = 3.0 * eps;
        layer_depth = 3.0 * eps;
      }
      const System sys = build_system(dom, spec);
      const Solution sol = solve_steady(sys);
      auto u = [](const Vec3& x) { return x[0] - x[0] * x[0]; };
      const double interior = layer_depth + spec.horizon;
      const double shift = mean_difference(sys, sol.u, u, interior);
      VerifyRecord r = base_record(
          "example1", sys, "u",
          name == std::string("vc-local") ? "constant" : (spec.formulation == Formulation::csr_sph ? "gaussian W, cut at 3eps" : ""));
      r.epsilon = eps;  // the paper's ε (for CSR: the Gaussian's width; its support is 3ε)
      set_norms(r, error_norms(sys, sol.u, u, shift));
      r.iterations = sol.report.iterations;
      r.neumann_c = sol.report.neumann_c;
      r.seconds = seconds_since(t0);
      out.push_back(r);
      if (spec.formulation != Formulation::csr_sph) {
        const bool ddm = spec.formulation == Formulation::ddm;
        auto u_eps = [eps, ddm, u](const Vec3& x) {
          const double d = std::min(x[0], 1.0 - x[0]);
          const double extra = d < eps ? (ddm ? (d - eps) * (d - eps) : (d - eps) * (d - eps) / (2.0 * eps)) : 0.0;
          return u(x) + extra;
        };
        VerifyRecord re = r;
        re.reference = "u_eps";
        set_norms(re, error_norms(sys, sol.u, u_eps, mean_difference(sys, sol.u, u_eps, interior)));
        out.push_back(re);
      }
    }
  }
  fill_orders(out);
  return out;
}

std::vector<VerifyRecord> verify_example2(const std::vector<double>& deltas) {
  std::vector<VerifyRecord> out;
  const auto shape = make_disc({0.0, 0.0, 0.0}, 1.0);
  const Domain dom = analytic_domain(*shape);
  auto exact = [](const Vec3& x) { return std::exp(x[0]) * std::cos(x[1]); };
  for (const std::string variant : {"paper", "consistent", "paper-refined", "consistent-refined"}) {
    const bool refined = variant.find("refined") != std::string::npos;
    for (std::size_t level = 0; level < deltas.size(); ++level) {
      // "-refined": h = δ²/(4 δ₀), so δ/h grows as δ shrinks (the paper's two limits taken in turn);
      // three levels at most (the fourth would need 5·10⁶ points).
      if (refined && level >= 3) break;
      const double delta = deltas[level];
      const auto t0 = std::chrono::steady_clock::now();
      ProblemSpec spec;
      spec.formulation = Formulation::vc_local;
      spec.kernel = "linear";
      spec.horizon = delta;
      spec.spacing = refined ? delta * delta / (4.0 * deltas[0]) : delta / 4.0;
      spec.epsilon = delta;
      if (variant.rfind("paper", 0) == 0) {
        spec.layer = LayerChoice::kernel;
        spec.layer_kernel = LayerKernel::linear;
        spec.reconstruct_boundary_value = false;
        spec.cut_cells = false;
      }
      BoundaryCondition bc;
      bc.kind = BoundaryKind::robin;
      bc.alpha = 1.0;
      // κ ∂u/∂n = −(u − u∞) holds for u* with u∞ = u* + ∂u*/∂n; on the unit circle n = p.
      bc.ambient = [exact](const Vec3& p, const Vec3&, double) {
        const double e = std::exp(p[0]);
        const double dn = p[0] * e * std::cos(p[1]) - p[1] * e * std::sin(p[1]);
        return exact(p) + dn;
      };
      spec.boundary = {bc};
      const System sys = build_system(dom, spec);
      const Solution sol = solve_steady(sys);
      VerifyRecord r = base_record("example2", sys, "u_exact", variant);
      set_norms(r, error_norms(sys, sol.u, exact));
      r.l2_interior = error_norms(sys, sol.u, exact, 0.0, 2.0 * delta).l2;
      r.iterations = sol.report.iterations;
      r.seconds = seconds_since(t0);
      out.push_back(r);
    }
  }
  fill_orders(out);
  return out;
}

std::vector<VerifyRecord> verify_example3(const std::vector<double>& epsilons, const std::vector<double>& alphas) {
  std::vector<VerifyRecord> out;
  const auto shape = make_interval(0.0, 1.0);
  const Domain dom = analytic_domain(*shape);
  const double g = 0.4, rate = 0.8;
  auto u_tilde = [g, rate](const Vec3& x) { return g * x[0] - 0.5 * rate * x[0] * x[0]; };
  for (const std::string name : {"ddm", "sph"}) {
    for (const bool correction : {true, false}) {
      for (double alpha : alphas) {
        for (double eps : epsilons) {
          const auto t0 = std::chrono::steady_clock::now();
          ProblemSpec spec;
          spec.formulation = parse_formulation(name);
          spec.kernel = "quintic";
          spec.horizon = eps;
          spec.epsilon = eps;
          spec.spacing = alpha * eps;
          spec.moment_correction = correction;
          spec.source_weight_phase = false;
          spec.source = [rate](const Vec3&, double) { return rate; };
          BoundaryCondition bc;
          bc.kind = BoundaryKind::flux;
          bc.flux = [g](const Vec3&, const Vec3&, double) { return -g; };  // ∂u/∂x = g at 0, −g at 1: ∂u/∂n = −g
          bc.flux_is_constant = true;
          spec.boundary = {bc};
          const System sys = build_system(dom, spec);
          std::vector<double> u(sys.size(), u_tilde({0.5, 0.0, 0.0}));
          TransientOptions to;
          to.scheme = TimeScheme::explicit_euler;
          to.t_end = 20.0;
          to.steady_tolerance = 1e-9;
          const TransientReport tr = solve_transient(sys, u, to);
          if (!tr.reached_steady) throw ConvergenceError("example 3 did not reach a steady state by t = 20");
          VerifyRecord r = base_record("example3", sys, "u", "alpha=" + std::to_string(alpha).substr(0, 5));
          set_norms(r, error_norms(sys, u, u_tilde, mean_difference(sys, u, u_tilde)));
          r.steps = tr.steps;
          r.neumann_c = tr.neumann_c;
          r.seconds = seconds_since(t0);
          out.push_back(r);
        }
      }
    }
  }
  fill_orders(out);
  return out;
}

std::unique_ptr<AnalyticShape> verification_shape(const std::string& name) {
  if (name == "ball") return make_ball({0.0, 0.0, 0.0}, 0.5);
  if (name == "torus") return make_torus({0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 0.6, 0.3);
  if (name == "box") return make_box({-0.5, -0.4, -0.35}, {0.5, 0.4, 0.35});
  if (name == "cylinder") return make_cylinder({0.0, 0.0, 0.0}, {0.0, 0.0, 1.0}, 0.4, 0.4);
  // Off the grid axes: no face or edge lines up with the grid.
  if (name == "box-turned") return make_rotated(make_box({-0.5, -0.4, -0.35}, {0.5, 0.4, 0.35}), {1.0, 2.0, 3.0}, 35.0, {0.0, 0.0, 0.0});
  if (name == "cylinder-turned") return make_cylinder({0.0, 0.0, 0.0}, {1.0, 2.0, 3.0}, 0.4, 0.4);
  throw ParameterError("unknown verification shape '" + name + "'; use ball, torus, box, cylinder, box-turned or cylinder-turned");
}

std::vector<VerifyRecord> verify_3d(const std::string& shape_name, const std::string& data, const std::string& variant,
                                    const std::vector<double>& spacings, bool moment_correction) {
  std::unique_ptr<AnalyticShape> shape;
  shape = verification_shape(shape_name);
  if (data != "robin" && data != "neumann") throw ParameterError("unknown verification data '" + data + "'; use robin or neumann");
  const Domain dom = analytic_domain(*shape);
  std::vector<VerifyRecord> out;
  for (double h : spacings) {
    const auto t0 = std::chrono::steady_clock::now();
    ProblemSpec spec;
    spec.formulation = Formulation::vc_local;
    spec.kernel = "quintic";
    spec.spacing = h;
    spec.horizon = 3.0 * h;
    spec.epsilon = 3.0 * h;
    spec.moment_correction = moment_correction;
    if (variant == "consistent" || variant == "consistent-unsplit") {
      spec.layer = LayerChoice::consistent;
      spec.face_split = variant == "consistent";
    } else if (variant == "consistent-only" || variant == "consistent-cut") {  // ablations of the default
      spec.layer = LayerChoice::consistent;
      spec.tangential_correction = false;
      spec.cut_cells = variant == "consistent-cut";
    } else if (variant == "constant" || variant == "constant-cell") {
      spec.layer = LayerChoice::kernel;
      spec.layer_kernel = LayerKernel::constant;
      spec.cell_average = variant == "constant-cell";
      spec.reconstruct_boundary_value = false;
      spec.cut_cells = false;  // the plain eq. (11): full cells at the nodes inside Ω
    } else if (variant == "smooth-cell-jacobian") {
      spec.layer = LayerChoice::kernel;
      spec.layer_kernel = LayerKernel::smooth;
      spec.cell_average = true;
      spec.jacobian = true;
      spec.cut_cells = false;
    } else {
      throw ParameterError("unknown verification variant '" + variant +
                           "'; use consistent, consistent-only, consistent-cut, constant, constant-cell or smooth-cell-jacobian");
    }
    spec.source = [](const Vec3& x, double) { return -manufactured_laplacian(x); };
    BoundaryCondition bc;
    if (data == "robin") {
      bc.kind = BoundaryKind::robin;
      bc.alpha = 1.0;
      bc.ambient = [](const Vec3& p, const Vec3& n, double) { return manufactured_u(p) + dot(manufactured_gradient(p), n); };
    } else {
      bc.kind = BoundaryKind::flux;
      bc.flux = [](const Vec3& p, const Vec3& n, double) { return dot(manufactured_gradient(p), n); };
    }
    spec.boundary = {bc};
    const System sys = build_system(dom, spec);
    const Solution sol = solve_steady(sys);
    const double shift = data == "neumann" ? mean_difference(sys, sol.u, manufactured_u) : 0.0;
    VerifyRecord r = base_record(shape_name + "-" + data, sys, "u_exact", variant);
    set_norms(r, error_norms(sys, sol.u, manufactured_u, shift));
    r.l2_interior = error_norms(sys, sol.u, manufactured_u, shift, 3.0 * h).l2;
    r.by_location = error_by_location(sys, sol.u, manufactured_u, shift);
    const std::vector<double> ub = boundary_values(sys, sol.u, 0.0);
    double worst = 0.0;
    for (std::size_t a = 0; a < sys.size(); ++a)
      if (sys.layer[a] != 0.0 && sys.inside[a] && -sys.s[a] < h)
        worst = std::max(worst, std::abs(ub[a] - shift - manufactured_u(sys.closest[a])));
    r.linf_boundary = worst;
    r.iterations = sol.report.iterations;
    r.neumann_c = sol.report.neumann_c;
    r.seconds = seconds_since(t0);
    out.push_back(r);
  }
  fill_orders(out);
  return out;
}

ProblemSpec manufactured_robin_spec(double h) {
  ProblemSpec spec;
  spec.spacing = h;
  spec.horizon = 3.0 * h;
  spec.epsilon = 3.0 * h;
  spec.source = [](const Vec3& x, double) { return -manufactured_laplacian(x); };
  BoundaryCondition bc;
  bc.kind = BoundaryKind::robin;
  bc.alpha = 1.0;
  bc.ambient = [](const Vec3& p, const Vec3& n, double) { return manufactured_u(p) + dot(manufactured_gradient(p), n); };
  spec.boundary = {bc};
  return spec;
}

std::vector<VerifyRecord> verify_mesh(const std::string& mesh_file, const std::string& normals, const std::string& variant,
                                      const std::vector<double>& spacings) {
  return verify_mesh(load_mesh(mesh_file), std::filesystem::path(mesh_file).stem().string(), normals, variant, spacings);
}

std::vector<VerifyRecord> verify_mesh(const TriangleMesh& mesh, const std::string& name, const std::string& normals,
                                      const std::string& variant, const std::vector<double>& spacings) {
  if (normals != "face" && normals != "smooth" && normals != "surface")
    throw ParameterError("unknown normals '" + normals + "'; use face, smooth or surface");
  if (variant != "consistent" && variant != "consistent-unsplit")
    throw ParameterError("unknown mesh verification variant '" + variant + "'; use consistent or consistent-unsplit");
  const ExactDistance exact(mesh);
  const std::vector<std::array<Vec3, 3>> corners = normals == "smooth" ? corner_normals(mesh, 30.0) : std::vector<std::array<Vec3, 3>>{};
  std::function<Vec3(int, const Vec3&)> normal;
  if (normals == "smooth") normal = [&](int tri, const Vec3& p) { return interpolated_normal(mesh, corners, tri, p); };
  // The field the system reads: exact s, and n at the closest point from the chosen normals.
  class Normals final : public DistanceField {
   public:
    Normals(const ExactDistance& e, const std::function<Vec3(int, const Vec3&)>& n) : e_(e), n_(n) {}
    SurfacePoint query(const Vec3& x) const override {
      SurfacePoint q = e_.query(x);
      if (n_ && q.triangle >= 0) {
        const Vec3 n = n_(q.triangle, q.closest);
        q.normal = dot(n, q.normal) < 0.0 && q.s != 0.0 ? -1.0 * n : n;
      }
      return q;
    }

   private:
    const ExactDistance& e_;
    const std::function<Vec3(int, const Vec3&)>& n_;
  } read(exact, normal);
  // "surface": the smooth surface through the vertices, with its own s, n and p.
  std::unique_ptr<SmoothSurface> smooth;
  if (normals == "surface") smooth = std::make_unique<SmoothSurface>(mesh, exact, 30.0);
  const DistanceField& base = smooth ? static_cast<const DistanceField&>(*smooth) : read;
  const MeshFaces faces(mesh, exact, base, 30.0, normal, smooth.get());
  Domain dom;
  dom.field = variant == "consistent" ? static_cast<const DistanceField*>(&faces) : &base;
  dom.bounds = bounding_box(mesh);
  std::vector<VerifyRecord> out;
  for (double h : spacings) {
    const auto t0 = std::chrono::steady_clock::now();
    ProblemSpec spec = manufactured_robin_spec(h);
    spec.face_split = variant == "consistent";  // the ablation reads one closest point per row, as face_split = false
    const System sys = build_system(dom, spec);
    const Solution sol = solve_steady(sys);
    VerifyRecord r = base_record(name + "-" + normals, sys, "u_exact", variant);
    set_norms(r, error_norms(sys, sol.u, manufactured_u));
    r.l2_interior = error_norms(sys, sol.u, manufactured_u, 0.0, 3.0 * h).l2;
    r.by_location = error_by_location(sys, sol.u, manufactured_u);
    r.iterations = sol.report.iterations;
    r.seconds = seconds_since(t0);
    out.push_back(r);
  }
  fill_orders(out);
  return out;
}

}  // namespace nlgeo
