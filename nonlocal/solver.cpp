#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include <nlgeo/geometry/named_enum.hpp>
#include <nlgeo/nonlocal/amg_preconditioner.hpp>
#include <nlgeo/nonlocal/detail/krylov.hpp>
#include <nlgeo/nonlocal/detail/owned_sums.hpp>
#include <nlgeo/nonlocal/detail/parallel.hpp>
#include <nlgeo/nonlocal/detail/system_matrix.hpp>
#include <nlgeo/nonlocal/multigrid.hpp>
#include <nlgeo/nonlocal/solver.hpp>

namespace nlgeo {

namespace detail {

void report_iteration(const SolverOptions& options, int iteration, double residual) {
  const double target = std::log(options.tolerance);
  const double fraction = residual > 0.0 && target < 0.0 ? std::clamp(std::log(residual) / target, 0.0, 1.0) : 1.0;
  options.progress(ProgressEvent{"conjugate gradients", fraction, iteration, -1, "iterations", "residual", residual});
}

}  // namespace detail

namespace {

/// The extreme eigenvalues of CG's Lanczos tridiagonal T (T_00 = 1/α_0, T_kk = 1/α_k +
/// β_{k−1}/α_{k−1}, T_{k,k+1} = √β_k / α_k): Ritz values of the preconditioned operator.
SpectrumEstimate lanczos_extremes(const std::vector<double>& alpha, const std::vector<double>& beta) {
  SpectrumEstimate out;
  const auto m = static_cast<Eigen::Index>(alpha.size());
  if (m == 0) return out;
  Eigen::VectorXd diagonal(m), off(std::max<Eigen::Index>(m - 1, 0));
  for (Eigen::Index k = 0; k < m; ++k) {
    const auto j = static_cast<std::size_t>(k);
    diagonal[k] = 1.0 / alpha[j] + (k > 0 ? beta[j - 1] / alpha[j - 1] : 0.0);
    if (k + 1 < m) off[k] = std::sqrt(beta[j]) / alpha[j];
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver;
  solver.computeFromTridiagonal(diagonal, off, Eigen::EigenvaluesOnly);
  out.lambda_min = solver.eigenvalues()[0];
  out.lambda_max = solver.eigenvalues()[m - 1];
  out.condition = out.lambda_min > 0.0 ? out.lambda_max / out.lambda_min : std::numeric_limits<double>::infinity();
  out.ritz_values = static_cast<int>(m);
  return out;
}

using detail::report_iteration;

using Vector = std::vector<double>;
using detail::for_each;
using detail::max_of;
using detail::owned_max;
using detail::owned_sum;
using detail::owns;
using detail::reduce_maxima;
using detail::reduce_sums;
using detail::sum;

struct Flux {
  double g = 0.0;
  double dg = 0.0;  // ∂g̃/∂u at the point
};

// g̃ of condition bc at foot point p with normal n, for the value u of a point with coefficient
// k, with the boundary value reconstructed over `depth`.
Flux flux_of(const BoundaryCondition& bc, const Vec3& p, const Vec3& n, double k, double u, double t, double depth) {
  switch (bc.kind) {
    case BoundaryKind::flux:
      return {bc.flux(p, n, t), 0.0};
    case BoundaryKind::robin: {
      // u(p) = u + depth g/κ with g = −α (u(p) − u∞): g = −α (u − u∞) / (1 + α depth / κ). A point
      // outside Γ (depth < 0: a cut cell, a face seen from beyond its edge) extrapolates outwards;
      // where α |depth| / κ nears 1 that is meaningless and flips the sign of the Robin term
      // (an indefinite system), so the extrapolation stops at half of it: α |depth| / κ ≤ ½.
      const double ae = bc.alpha / (1.0 + bc.alpha * std::max(depth, -0.5 * k / bc.alpha) / k);
      return {-ae * (u - bc.ambient(p, n, t)), -ae};
    }
    case BoundaryKind::nonlinear: {
      // As for Robin: the outward extrapolation stops where |depth g'(u)| / κ reaches ½.
      const double slope = std::abs(bc.nonlinear_derivative(p, n, u));
      if (depth < 0.0 && slope > 0.0) depth = std::max(depth, -0.5 * k / slope);
      double up = u;
      for (int it = 0; it < 50 && depth != 0.0; ++it) {  // up − u − depth g(up)/κ = 0
        const double r = up - u - depth * bc.nonlinear(p, n, up) / k;
        const double dr = 1.0 - depth * bc.nonlinear_derivative(p, n, up) / k;
        const double step = r / dr;
        up -= step;
        if (std::abs(step) <= 1e-14 * (1.0 + std::abs(up))) break;
      }
      const double g = bc.nonlinear(p, n, up), gp = bc.nonlinear_derivative(p, n, up);
      return {g, gp / (1.0 - depth * gp / k)};
    }
    case BoundaryKind::value:
      return {0.0, 0.0};
  }
  return {};
}

// g̃ at point a for point value u, with the boundary value reconstructed over `depth`.
Flux flux_at(const System& sys, std::size_t a, double u, double t, double depth) {
  const bool at_point = sys.spec.formulation == Formulation::csr_sph;  // eq. (16b): g at x itself
  const Vec3 p = at_point ? sys.points.nodes.position(a) : sys.closest[a];
  return flux_of(sys.condition(sys.region[a]), p, sys.normal[a], sys.kappa[a], u, t, depth);
}

// g̃ of a face term (another face's share of a point's layer near an edge or corner).
Flux flux_at(const System& sys, const FaceTerm& term, double u, double t) {
  return flux_of(sys.condition(term.region), term.closest, term.normal, sys.kappa[term.point], u, t, term.depth);
}

// The boundary term ζ^b g̃(u) linearised at u: term_i ≈ q_i − D_i u_i.
struct Linearisation {
  Vector q, diag;
  bool exact = true;  // the linearisation is the problem itself (linear, local data)
};

Linearisation linearise(const System& sys, const Vector& u, double t) {
  const std::size_t n = sys.size();
  Linearisation lin;
  lin.q.assign(n, 0.0);
  lin.diag.assign(n, 0.0);
  const bool nonlocal = sys.spec.formulation == Formulation::vc_nonlocal;
  lin.exact = !sys.has_nonlinear && !(nonlocal && sys.has_robin);
  std::vector<double> g_all;
  if (nonlocal) {  // g̃ at every point of Ω the averages read
    g_all.assign(n, 0.0);
    for_each(n, [&](std::size_t a) {
      if (sys.inside[a] && !sys.fixed[a]) {
        const double depth = sys.spec.reconstruct_boundary_value ? -sys.s[a] : 0.0;
        g_all[a] = flux_at(sys, a, u[a], t, depth).g;
      }
    });
  }
  for_each(n, [&](std::size_t a) {
    const double z = sys.layer[a];
    if (z == 0.0) return;
    const Flux f = flux_at(sys, a, u[a], t, sys.reconstruction_depth[a]);
    const double d = -z * f.dg;
    lin.diag[a] = d;
    if (nonlocal) {
      double avg = 0.0;
      for (auto k = static_cast<std::size_t>(sys.average_begin[a]); k < static_cast<std::size_t>(sys.average_begin[a + 1]); ++k)
        avg += sys.average_weight[k] * g_all[static_cast<std::size_t>(sys.average_index[k])];
      lin.q[a] = z * avg + d * u[a];
    } else {
      lin.q[a] = z * f.g + d * u[a];
    }
  });
  for (const FaceTerm& term : sys.face_terms) {  // in point order: the same sums for any thread count
    const std::size_t a = term.point;
    const Flux f = flux_at(sys, term, u[a], t);
    const double d = -term.layer * f.dg;
    lin.diag[a] += d;
    lin.q[a] += term.layer * f.g + d * u[a];
  }
  return lin;
}

// b_i = w_i f(x_i, t) at the free points.
Vector volume_source(const System& sys, double t) {
  Vector b(sys.size(), 0.0);
  if (!sys.spec.source) return b;
  for_each(sys.size(), [&](std::size_t a) {
    if (sys.source_weight[a] != 0.0) b[a] = sys.source_weight[a] * sys.spec.source(sys.points.nodes.position(a), t);
  });
  return b;
}

// u at the fixed points (value collars) at time t, 0 elsewhere.
Vector fixed_values(const System& sys, double t) {
  Vector v(sys.size(), 0.0);
  if (!sys.has_value) return v;
  for_each(sys.size(), [&](std::size_t a) {
    if (sys.fixed[a]) v[a] = sys.condition(sys.region[a]).value(sys.points.nodes.position(a), sys.normal[a], t);
  });
  return v;
}

// Makes Σ V b = 0 for a pure Neumann problem: returns c with b ← b − c ζ^b (eq. 22b).
double apply_neumann_correction(const System& sys, Vector& b) {
  if (!sys.pure_neumann) return 0.0;
  const auto& v = sys.points.volume;
  const double total = owned_sum(sys, [&](std::size_t a) { return v[a] * b[a]; });
  if (!sys.spec.neumann_correction) return 0.0;
  if (!(sys.layer_sum > 0.0))
    throw ParameterError(
        "the pure Neumann problem has no boundary layer to carry the correction c (the layer sum is 0); check epsilon and h");
  const double c = total / sys.layer_sum;
  for_each(sys.size(), [&](std::size_t a) { b[a] -= c * sys.layer[a]; });
  for (const FaceTerm& term : sys.face_terms) b[term.point] -= c * term.layer;
  return c;
}

/// The preconditioner of a CG solve: Jacobi's diagonal or one of the hierarchies, built once.
class Preconditioner {
 public:
  Preconditioner(const System& sys, double sigma, double tau, const Vector& diag, PreconditionerChoice choice) {
    const auto start = std::chrono::steady_clock::now();
    switch (choice) {
      case PreconditionerChoice::jacobi:
        inv_ = detail::system_inverse_diagonal(sys, sigma, tau, diag);
        break;
      case PreconditionerChoice::multigrid:
        multigrid_ = std::make_unique<MultigridPreconditioner>(sys, sigma, tau, diag);
        break;
      case PreconditionerChoice::amg:
      case PreconditionerChoice::amg_surrogate:
        amg_ = std::make_unique<AmgPreconditioner>(sys, sigma, tau, diag,
                                                   choice == PreconditionerChoice::amg ? AmgMatrix::full : AmgMatrix::surrogate);
        break;
    }
    seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  void apply(const Vector& r, Vector& z) const {
    if (multigrid_) return multigrid_->apply(r, z);
    if (amg_) return amg_->apply(r, z);
    for_each(r.size(), [&](std::size_t a) { z[a] = inv_[a] * r[a]; });
  }
  /// Its set-up time.
  double seconds() const { return seconds_; }

 private:
  Vector inv_;
  std::unique_ptr<MultigridPreconditioner> multigrid_;
  std::unique_ptr<AmgPreconditioner> amg_;
  double seconds_ = 0.0;
};

/// A CG solve's outcome, with its step lengths α_k and β_k: the Lanczos tridiagonal of the
/// preconditioned operator.
struct CgResult : LinearSolveResult {
  std::vector<double> alpha, beta;
};

/// The error for a CG breakdown: the system is not positive definite. With the consistent layer
/// that happens where the geometry is not resolved by δ (walls thinner than the horizon): rows
/// whose layer weight is negative make a Robin condition pull the wrong way.
ConvergenceError indefinite_system(const System& sys, const CgResult& cg) {
  std::string why =
      "the discrete system is not positive definite (conjugate gradients broke down at iteration " + std::to_string(cg.iterations) + ")";
  if (sys.negative_layer_points > 0 && sys.layer_sum > 0.0)
    why += ": " + std::to_string(sys.negative_layer_points) + " Robin boundary-layer weights are negative, summing to " +
           format_number(100.0 * sys.negative_layer_weight / sys.layer_sum) +
           "% of the layer, where the horizon delta does not resolve the part (walls thinner than delta, slivers, unresolved defects)";
  return ConvergenceError(why + "; use a smaller h and delta (the thin-wall warning names the thinnest wall), or repair the mesh");
}

// Solves V (σ x + τ (−L x + D x)) = V b on the free points by preconditioned CG (options'
// choice, or `given` when it is set up already), starting from x (fixed entries of x are ignored
// and returned as 0). `project` removes the constant mode (pure Neumann, σ = 0).
CgResult conjugate_gradients(const System& sys, double sigma, double tau, const Vector& diag, const Vector& b, Vector& x,
                             const SolverOptions& options, bool project, const Preconditioner* given = nullptr) {
  if (options.linear_solver) {
    CgResult out;
    static_cast<LinearSolveResult&>(out) = options.linear_solver->solve(sys, {sigma, tau, &diag, project}, b, x, options);
    return out;
  }
  if (sys.part.distributed())
    throw ParameterError("a distributed system is solved through its ranks' linear solver (MpiSession::slab_solver), not the built-in CG");
  const std::size_t n = sys.size();
  const auto& v = sys.points.volume;
  std::unique_ptr<Preconditioner> own;
  if (given == nullptr) given = (own = std::make_unique<Preconditioner>(sys, sigma, tau, diag, options.preconditioner)).get();
  auto precondition = [given](const Vector& r, Vector& z) { given->apply(r, z); };
  Vector lx;
  auto apply_m = [&](const Vector& in, Vector& out) { detail::apply_system_matrix(sys, sigma, tau, diag, in, out, lx); };
  const double count_free = static_cast<double>(n - sys.fixed_count);
  auto remove_mean = [&](Vector& r) {  // Euclidean: the range of M is ⊥ to the constants
    if (!project) return;
    const double m = sum(n, [&](std::size_t a) { return sys.fixed[a] ? 0.0 : r[a]; }) / count_free;
    for_each(n, [&](std::size_t a) {
      if (!sys.fixed[a]) r[a] -= m;
    });
  };
  for_each(n, [&](std::size_t a) {
    if (sys.fixed[a]) x[a] = 0.0;
  });
  Vector rhs(n);
  for_each(n, [&](std::size_t a) { rhs[a] = sys.fixed[a] ? 0.0 : v[a] * b[a]; });
  remove_mean(rhs);
  const double norm_b = std::sqrt(sum(n, [&](std::size_t a) { return rhs[a] * rhs[a]; }));
  CgResult result;
  result.setup_seconds = own ? own->seconds() : 0.0;
  if (norm_b == 0.0) {
    std::fill(x.begin(), x.end(), 0.0);
    result.converged = true;
    return result;
  }
  const int max_it = options.max_iterations > 0 ? options.max_iterations : 20000;
  Vector r(n), z(n), p(n), q(n);
  apply_m(x, q);
  for_each(n, [&](std::size_t a) { r[a] = rhs[a] - q[a]; });
  rhs = Vector{};  // read once: its memory goes before the iterations
  remove_mean(r);
  precondition(r, z);
  p = z;
  double rz = sum(n, [&](std::size_t a) { return r[a] * z[a]; });
  double rnorm = std::sqrt(sum(n, [&](std::size_t a) { return r[a] * r[a]; }));
  int it = 0;
  while (rnorm > options.tolerance * norm_b && it < max_it) {
    apply_m(p, q);
    const double pq = sum(n, [&](std::size_t a) { return p[a] * q[a]; });
    if (!(pq > 0.0)) {  // breakdown: M not positive on p
      result.breakdown = true;
      break;
    }
    const double alpha = rz / pq;
    result.alpha.push_back(alpha);
    for_each(n, [&](std::size_t a) {
      x[a] += alpha * p[a];
      r[a] -= alpha * q[a];
    });
    remove_mean(r);
    precondition(r, z);
    const double rz_new = sum(n, [&](std::size_t a) { return r[a] * z[a]; });
    const double beta = rz_new / rz;
    result.beta.push_back(beta);
    rz = rz_new;
    for_each(n, [&](std::size_t a) { p[a] = z[a] + beta * p[a]; });
    rnorm = std::sqrt(sum(n, [&](std::size_t a) { return r[a] * r[a]; }));
    ++it;
    if (options.progress) report_iteration(options, it, rnorm / norm_b);
  }
  result.iterations = it;
  result.residual = rnorm / norm_b;
  result.converged = rnorm <= options.tolerance * norm_b;
  return result;
}

double inside_volume(const System& sys) {
  return owned_sum(sys, [&](std::size_t a) { return sys.inside[a] ? sys.points.volume[a] : 0.0; });
}

void fix_constant(const System& sys, Vector& u, const SolverOptions& options) {
  const auto& v = sys.points.volume;
  const double vol = inside_volume(sys);
  const double mass = owned_sum(sys, [&](std::size_t a) { return sys.inside[a] ? v[a] * u[a] : 0.0; });
  const double target = options.nullspace == NullspaceChoice::mean ? options.nullspace_value * vol : options.nullspace_value;
  const double shift = (target - mass) / vol;
  for_each(sys.size(), [&](std::size_t a) { u[a] += shift; });
}

// b_free += (L u_c)_free for the fixed values u_c (they are known: move them to the right side).
void add_fixed_contribution(const System& sys, const Vector& uc, Vector& b) {
  if (!sys.has_value) return;
  Vector lu;
  sys.op->apply(uc, lu);
  for_each(sys.size(), [&](std::size_t a) {
    if (!sys.fixed[a]) b[a] += lu[a];
  });
}

}  // namespace

NullspaceChoice parse_nullspace_choice(const std::string& name) {
  return parse_named_enum<NullspaceChoice>(name, kNullspaceChoices, "nullspace rule");
}

PreconditionerChoice parse_preconditioner_choice(const std::string& name) {
  for (const PreconditionerChoice choice : kPreconditionerChoices)
    if (name == to_string(choice)) return choice;
  throw ParameterError("unknown preconditioner '" + name + "'; valid: " + joined_names<PreconditionerChoice>(kPreconditionerChoices) +
                       " (the amg ones build with PETSc only)");
}

TimeScheme parse_time_scheme(const std::string& name) {
  // Also the long and short forms "explicit-euler", "implicit-euler" and "cn".
  if (name == "explicit-euler") return TimeScheme::explicit_euler;
  if (name == "implicit-euler") return TimeScheme::implicit_euler;
  if (name == "cn") return TimeScheme::crank_nicolson;
  return parse_named_enum<TimeScheme>(name, kTimeSchemes, "time scheme");
}

Solution solve_steady(const System& sys, const SolverOptions& options, double t) {
  const std::size_t n = sys.size();
  Solution sol;
  const Vector uc = fixed_values(sys, t);
  const Vector f = volume_source(sys, t);
  const int max_outer = std::max(1, options.max_outer_iterations);
  Vector x(n, 0.0);
  auto with_fixed = [&](const Vector& free) {  // u: x on the free points, the data on the fixed
    Vector u(n);
    for_each(n, [&](std::size_t a) { u[a] = sys.fixed[a] ? uc[a] : free[a]; });
    return u;
  };
  for (int outer = 1; outer <= max_outer; ++outer) {
    const Linearisation lin = linearise(sys, with_fixed(x), t);
    Vector b(n);
    for_each(n, [&](std::size_t a) { b[a] = sys.fixed[a] ? 0.0 : lin.q[a] + f[a]; });
    if (sys.pure_neumann) {
      const auto& v = sys.points.volume;
      const double total = owned_sum(sys, [&](std::size_t a) { return v[a] * b[a]; });
      const double scale = owned_sum(sys, [&](std::size_t a) { return v[a] * std::abs(b[a]); });
      if (!sys.spec.neumann_correction && std::abs(total) > 1e-10 * scale)
        throw ParameterError("the pure Neumann problem is singular and its discrete data are incompatible: the sources and fluxes sum to " +
                             format_number(total) + " (of " + format_number(scale) +
                             " in absolute value) instead of 0; turn the Neumann correction c on (eq. 22b) or make the data balance");
      sol.report.neumann_c = apply_neumann_correction(sys, b);
    }
    add_fixed_contribution(sys, uc, b);
    const Vector previous = lin.exact ? Vector{} : x;  // the outer iteration's change (not needed when linear)
    const CgResult cg = conjugate_gradients(sys, 0.0, 1.0, lin.diag, b, x, options, sys.pure_neumann);
    sol.report.iterations = cg.iterations;
    sol.report.total_iterations += cg.iterations;
    sol.report.setup_seconds += cg.setup_seconds;
    if (options.estimate_spectrum) sol.report.spectrum = lanczos_extremes(cg.alpha, cg.beta);
    sol.report.residual = cg.residual;
    sol.report.outer_iterations = outer;
    if (!cg.converged && cg.breakdown) throw indefinite_system(sys, cg);
    if (!cg.converged) {
      throw ConvergenceError("conjugate gradients did not converge: relative residual " + format_number(cg.residual) + " after " +
                             std::to_string(cg.iterations) + " iterations (tolerance " + format_number(options.tolerance) +
                             "); raise the iteration limit, loosen the tolerance, or check that the problem is well posed (a Robin or "
                             "value condition, or compatible Neumann data)");
    }
    if (lin.exact) {
      sol.report.converged = true;
      break;
    }
    const double change = owned_max(sys, [&](std::size_t a) { return std::abs(x[a] - previous[a]); });
    const double scale = owned_max(sys, [&](std::size_t a) { return std::abs(x[a]); });
    if (change <= options.outer_tolerance * (1.0 + scale)) {
      sol.report.converged = true;
      break;
    }
    if (outer == max_outer)
      throw ConvergenceError("the nonlinear/nonlocal boundary iteration did not converge in " + std::to_string(max_outer) +
                             " iterations (last change " + format_number(change) + "); raise the limit or check that g is decreasing in u");
  }
  const std::string pcg = options.linear_solver ? options.linear_solver->method() : "pcg-" + to_string(options.preconditioner);
  sol.report.method =
      sys.has_nonlinear ? "newton + " + pcg : (sys.spec.formulation == Formulation::vc_nonlocal && sys.has_robin ? "picard + " + pcg : pcg);
  sol.u = with_fixed(x);
  if (sys.pure_neumann) fix_constant(sys, sol.u, options);
  return sol;
}

namespace {

/// The largest eigenvalue of A = −L + D on the free points, from `steps` Lanczos steps in the V
/// inner product (A is self-adjoint in it): the largest Ritz value θ plus its residual bound,
/// plus 1% of θ. Ritz values approach λ_max from below; the margin covers what 40 steps leave.
double lanczos_lambda_max(const System& sys, const Vector& diag, int steps) {
  const std::size_t n = sys.size();
  Vector weight(n), lq, halo;
  for_each(n, [&](std::size_t i) { weight[i] = sys.fixed[i] || !owns(sys, i) ? 0.0 : sys.points.volume[i]; });
  const auto apply = [&](const Vector& q, Vector& w) {
    const Vector* in = &q;
    if (sys.part.distributed()) {  // the halo's q from its owners
      halo = q;
      sys.part.ranks->exchange(sys.part, halo);
      in = &halo;
    }
    sys.op->apply(*in, lq);
    for_each(n, [&](std::size_t i) { w[i] = sys.fixed[i] ? 0.0 : -lq[i] + diag[i] * (*in)[i]; });
  };
  const auto total = [&](double partial) {
    reduce_sums(sys, std::span<double>(&partial, 1));
    return partial;
  };
  const detail::RitzValue top = detail::lanczos_largest(n, apply, weight, steps, sys.part.global_first, total);
  return top.theta + top.residual + 0.01 * std::abs(top.theta);
}

/// Explicit Euler's stability limits at state u and time t (D linearised there): 2 / Gershgorin's
/// bound of −L + D (guaranteed, often 1.5–2× too small), and 2 / the Lanczos estimate when that is
/// the smaller bound.
struct DtLimits {
  double gershgorin = 0.0, estimate = 0.0;
  double lambda_max = 0.0;
};
DtLimits dt_limits_at(const System& sys, const Vector& u, double t) {
  const Linearisation lin = linearise(sys, u, t);
  const double dmax = owned_max(sys, [&](std::size_t a) { return lin.diag[a]; });
  DtLimits out;
  double row_sums = sys.op->row_sum_bound();  // a halo row's is at most its owner's (it misses neighbours)
  reduce_maxima(sys, std::span<double>(&row_sums, 1));
  const double bound = row_sums + dmax;
  out.lambda_max = std::min(bound, lanczos_lambda_max(sys, lin.diag, 40));
  if (!(out.lambda_max > 0.0)) out.lambda_max = bound;
  out.gershgorin = 2.0 / bound;
  out.estimate = 2.0 / out.lambda_max;
  return out;
}

}  // namespace

double explicit_dt_limit(const System& sys) { return dt_limits_at(sys, Vector(sys.size(), 0.0), 0.0).estimate; }

ExplicitDtLimits explicit_dt_limits(const System& sys, const std::vector<double>& u, double t) {
  if (u.size() != sys.size())
    throw ParameterError("state has " + std::to_string(u.size()) + " values for " + std::to_string(sys.size()) + " points");
  const DtLimits limits = dt_limits_at(sys, u, t);
  return {limits.estimate, limits.gershgorin};
}

namespace {

/// The step of a transient run and the number of steps: the requested dt, or 0.9 of the explicit
/// limit ("auto"), checked against that limit for explicit Euler, then shortened so that a whole
/// number of steps ends at t_end.
std::pair<double, long> time_step(const TransientOptions& options, double dt_limit) {
  double dt = options.dt;
  if (options.scheme == TimeScheme::explicit_euler) {
    if (dt <= 0.0) dt = 0.9 * dt_limit;
    if (dt > dt_limit * (1.0 + 1e-12) && !options.force)
      throw ParameterError("explicit time step dt = " + format_number(dt) + " is above the stability limit " + format_number(dt_limit) +
                           " (2 / the largest eigenvalue of the operator, estimated by Lanczos); use dt <= " + format_number(dt_limit) +
                           ", dt = auto, an implicit scheme, or force it");
  } else if (!(dt > 0.0)) {
    throw ParameterError("the implicit schemes need a time step dt > 0 (auto is only for explicit Euler)");
  }
  const long steps = static_cast<long>(std::ceil((options.t_end - options.t_start) / dt - 1e-9));
  return {(options.t_end - options.t_start) / static_cast<double>(steps), steps};
}

/// One step of a transient run, u^n → u^{n+1}, by the run's scheme; it keeps what carries over
/// between steps (the operator's scratch vector and the multigrid or AMG hierarchy, kept while D
/// does not depend on u).
class TimeStepper {
 public:
  TimeStepper(const System& sys, const TransientOptions& options, double dt, TransientReport& rep)
      : sys_(sys), options_(options), dt_(dt), rep_(rep), n_(sys.size()), x_(sys.size()) {}

  /// u^{n+1} at t_next into `next` (fixed points hold their values at t_next).
  void step(long step, double t, double t_next, const Vector& u, Vector& next) {
    if (options_.scheme == TimeScheme::explicit_euler)
      explicit_euler(t, t_next, u, next);
    else
      theta_scheme(step, t, t_next, u, next);
  }

 private:
  /// b(t, u) = q − D u + w f − c ζ^b + (L u_c) on free points: the part of the right side that is
  /// not −(−L u) for the free values. The fixed values enter separately, at the times each scheme
  /// needs them.
  Vector rhs(double t, const Vector& state, Linearisation& lin) {
    lin = linearise(sys_, state, t);
    const Vector f = volume_source(sys_, t);
    Vector b(n_);
    for_each(n_, [&](std::size_t a) { b[a] = sys_.fixed[a] ? 0.0 : lin.q[a] + f[a]; });
    if (sys_.pure_neumann && sys_.spec.neumann_correction) rep_.neumann_c = apply_neumann_correction(sys_, b);
    return b;
  }

  void explicit_euler(double t, double t_next, const Vector& u, Vector& next) {
    Linearisation lin;
    const Vector b = rhs(t, u, lin);
    sys_.op->apply(u, lu_);
    const Vector uc_next = fixed_values(sys_, t_next);
    for_each(n_, [&](std::size_t a) { next[a] = sys_.fixed[a] ? uc_next[a] : u[a] + dt_ * (lu_[a] + b[a] - lin.diag[a] * u[a]); });
    if (sys_.part.distributed()) sys_.part.ranks->exchange(sys_.part, next);  // the halo rows read beyond the window
  }

  /// θ-scheme: (I + θ dt A) u^{n+1} = u^n − (1 − θ) dt A u^n + dt [θ b^{n+1} + (1 − θ) b^n],
  /// A u = −L u + D u on the free points, D and q linearised at u^n; θ = 1 implicit Euler, ½
  /// Crank–Nicolson.
  void theta_scheme(long step, double t, double t_next, const Vector& u, Vector& next) {
    const double theta = options_.scheme == TimeScheme::implicit_euler ? 1.0 : 0.5;
    Linearisation lin, lin_next;
    const Vector uc_next = fixed_values(sys_, t_next);
    const Vector b_next = rhs(t_next, u, lin_next);
    Vector state = u;
    for_each(n_, [&](std::size_t a) {
      if (sys_.fixed[a]) state[a] = 0.0;
    });
    Vector b(n_);
    if (theta < 1.0) {
      const Vector b_now = rhs(t, u, lin);
      const Vector uc = fixed_values(sys_, t);
      sys_.op->apply(state, lu_);
      for_each(n_, [&](std::size_t a) {
        b[a] = sys_.fixed[a]
                   ? 0.0
                   : u[a] / dt_ - (1.0 - theta) * (-lu_[a] + lin_next.diag[a] * u[a]) + theta * b_next[a] + (1.0 - theta) * b_now[a];
      });
      // fixed values at both times enter through L u_c
      Vector mix(n_);
      for_each(n_, [&](std::size_t a) { mix[a] = sys_.fixed[a] ? theta * uc_next[a] + (1.0 - theta) * uc[a] : 0.0; });
      add_fixed_contribution(sys_, mix, b);
    } else {
      for_each(n_, [&](std::size_t a) { b[a] = sys_.fixed[a] ? 0.0 : u[a] / dt_ + b_next[a]; });
      add_fixed_contribution(sys_, uc_next, b);
    }
    x_ = u;
    // One multigrid or AMG hierarchy for the run while D does not depend on u (linear data).
    if (!options_.linear.linear_solver && options_.linear.preconditioner != PreconditionerChoice::jacobi &&
        (!hierarchy_ || !lin_next.exact))
      hierarchy_ = std::make_unique<Preconditioner>(sys_, 1.0 / dt_, theta, lin_next.diag, options_.linear.preconditioner);
    const CgResult cg = conjugate_gradients(sys_, 1.0 / dt_, theta, lin_next.diag, b, x_, options_.linear, false, hierarchy_.get());
    rep_.linear_iterations += cg.iterations;
    if (!cg.converged)
      throw ConvergenceError("the linear solve of time step " + std::to_string(step) + " (t = " + format_number(t_next) +
                             ") did not converge: relative residual " + format_number(cg.residual) + " after " +
                             std::to_string(cg.iterations) + " iterations");
    for_each(n_, [&](std::size_t a) { next[a] = sys_.fixed[a] ? uc_next[a] : x_[a]; });
  }

  const System& sys_;
  const TransientOptions& options_;
  const double dt_;
  TransientReport& rep_;
  const std::size_t n_;
  Vector lu_, x_;
  std::unique_ptr<Preconditioner> hierarchy_;
};

/// @throw ConvergenceError when the new state is not finite or its largest value `size` exceeds
/// `blowup` (1e10 times the initial scale).
void refuse_blow_up(long step, double t_next, double size, double change, double blowup, double dt, double dt_limit) {
  if (std::isfinite(size) && std::isfinite(change) && size <= blowup) return;
  std::ostringstream msg;
  msg << "the solution blew up at step " << step << " (t = " << format_number(t_next) << "): "
      << (std::isfinite(size) ? "max |u| = " + format_number(size) + " exceeds 1e10 times the initial scale"
                              : std::string("non-finite values"))
      << "; dt = " << format_number(dt) << ", stability limit " << format_number(dt_limit) << " — use a smaller dt or an implicit scheme";
  throw ConvergenceError(msg.str());
}

}  // namespace

TransientReport solve_transient(const System& sys, Vector& u, const TransientOptions& options) {
  const std::size_t n = sys.size();
  if (u.size() != n) throw ParameterError("initial state has " + std::to_string(u.size()) + " values for " + std::to_string(n) + " points");
  if (!(options.t_end > options.t_start)) throw ParameterError("t_end must be after t_start");
  TransientReport rep;
  const auto& v = sys.points.volume;
  const ExplicitDtLimits limits = options.limits ? *options.limits : explicit_dt_limits(sys, u, options.t_start);
  rep.dt_limit = limits.estimate;
  rep.dt_limit_gershgorin = limits.gershgorin;
  const auto [dt, steps] = time_step(options, rep.dt_limit);
  rep.dt = dt;
  auto mass = [&](const Vector& w) { return owned_sum(sys, [&](std::size_t a) { return sys.inside[a] ? v[a] * w[a] : 0.0; }); };
  {
    const Vector uc = fixed_values(sys, options.t_start);
    for_each(n, [&](std::size_t a) {
      if (sys.fixed[a]) u[a] = uc[a];
    });
  }
  rep.mass_initial = mass(u);
  const double scale0 = std::max(1.0, owned_max(sys, [&](std::size_t a) { return std::abs(u[a]); }));
  const double blowup = 1e10 * scale0;
  if (options.observer) options.observer(0, options.t_start, u);

  TimeStepper stepper(sys, options, dt, rep);
  Vector next(n);
  double t = options.t_start;
  for (long step = 1; step <= steps; ++step) {
    const double t_next = options.t_start + dt * static_cast<double>(step);
    stepper.step(step, t, t_next, u, next);
    const double change = owned_max(sys, [&](std::size_t a) { return std::abs(next[a] - u[a]); });
    const double size = owned_max(sys, [&](std::size_t a) { return std::isfinite(next[a]) ? std::abs(next[a]) : HUGE_VAL; });
    refuse_blow_up(step, t_next, size, change, blowup, dt, rep.dt_limit);
    u.swap(next);
    t = t_next;
    rep.steps = step;
    if (options.progress)
      options.progress(
          ProgressEvent{"time stepping", static_cast<double>(step) / static_cast<double>(steps), step, steps, "steps", "t", t});
    const bool steady = options.steady_tolerance > 0.0 && change / dt < options.steady_tolerance;
    if (options.observer && ((options.output_every > 0 && step % options.output_every == 0) || step == steps || steady))
      options.observer(step, t, u);
    if (steady) {
      rep.reached_steady = true;
      break;
    }
  }
  rep.t = t;
  rep.mass_final = mass(u);
  return rep;
}

namespace {

/// Σ_{i free} V_i (L(χu) − u L(χ))_i for the collar χ of each region with fixed points.
std::vector<double> collar_fluxes(const System& sys, const Vector& u, std::size_t regions) {
  const std::size_t n = sys.size();
  if (sys.fixed_count == 0) return std::vector<double>(regions, 0.0);
  double count = static_cast<double>(regions);  // the same on every rank
  for (std::size_t a = 0; a < n; ++a)
    if (sys.fixed[a]) count = std::max(count, std::max(0, sys.region[a]) + 1.0);
  reduce_maxima(sys, std::span<double>(&count, 1));
  std::vector<double> flux(static_cast<std::size_t>(count), 0.0);
  const auto [first, last] = sys.owned();
  Vector chi_u(n), chi(n), l_chi_u, l_chi;
  for (std::size_t r = 0; r < flux.size(); ++r) {
    bool any = false;
    for (std::size_t a = 0; a < n; ++a) {
      const bool in = sys.fixed[a] && static_cast<std::size_t>(std::max(0, sys.region[a])) == r;
      chi[a] = in ? 1.0 : 0.0;
      chi_u[a] = in ? u[a] : 0.0;
      any = any || in;
    }
    if (!any) continue;
    sys.op->apply(chi_u, l_chi_u);
    sys.op->apply(chi, l_chi);
    for (std::size_t a = first; a < last; ++a)
      if (!sys.fixed[a]) flux[r] += sys.points.volume[a] * (l_chi_u[a] - u[a] * l_chi[a]);
  }
  reduce_sums(sys, flux);
  return flux;
}

}  // namespace

Diagnostics diagnose(const System& sys, const Vector& u, double t, double neumann_c) {
  const std::size_t n = sys.size();
  const auto& v = sys.points.volume;
  Diagnostics dg;
  dg.mass = owned_sum(sys, [&](std::size_t a) { return sys.inside[a] ? v[a] * u[a] : 0.0; });
  const Linearisation lin = linearise(sys, u, t);
  double regions = 1.0;  // the same count on every rank
  for (std::size_t a = 0; a < n; ++a) regions = std::max(regions, sys.region[a] + 1.0);
  for (const FaceTerm& term : sys.face_terms) regions = std::max(regions, term.region + 1.0);
  reduce_maxima(sys, std::span<double>(&regions, 1));
  dg.region_flux.assign(static_cast<std::size_t>(regions), 0.0);
  const auto [first, last] = sys.owned();
  double gross = 0.0;
  for (std::size_t a = first; a < last; ++a) {
    if (lin.q[a] == 0.0 && lin.diag[a] == 0.0) continue;
    const double flux = v[a] * (lin.q[a] - lin.diag[a] * u[a]);
    dg.region_flux[static_cast<std::size_t>(std::max(0, sys.region[a]))] += flux;
    gross += std::abs(flux);
  }
  for (const FaceTerm& term : sys.face_terms) {  // a face term's flux belongs to its own face's region
    if (!owns(sys, term.point)) continue;
    const double flux = v[term.point] * term.layer * flux_at(sys, term, u[term.point], t).g;
    dg.region_flux[static_cast<std::size_t>(std::max(0, term.region))] += flux;
    dg.region_flux[static_cast<std::size_t>(std::max(0, sys.region[term.point]))] -= flux;
    gross += std::abs(flux);
  }
  reduce_sums(sys, dg.region_flux);
  const Vector f = volume_source(sys, t);
  dg.source_total = owned_sum(sys, [&](std::size_t a) { return v[a] * f[a]; });
  reduce_sums(sys, std::span<double>(&gross, 1));
  gross += owned_sum(sys, [&](std::size_t a) { return std::abs(v[a] * f[a]); });
  dg.layer_sum = sys.layer_sum;
  dg.correction_total = -neumann_c * sys.layer_sum;
  dg.collar_flux = collar_fluxes(sys, u, dg.region_flux.size());
  dg.balance = dg.source_total + dg.correction_total;
  dg.gross = gross + std::abs(dg.correction_total);
  for (double r : dg.region_flux) dg.balance += r;
  for (double r : dg.collar_flux) {
    dg.balance += r;
    dg.gross += std::abs(r);
  }
  return dg;
}

namespace {

// The first owned point where |e| is the (global) maximum, and its place; over the ranks, the
// lowest rank that holds one gives it (the others add zeros).
void locate_largest(const System& sys, const std::vector<char>& use, const std::vector<double>& e, ErrorNorms& out) {
  const auto [first, last] = sys.owned();
  std::size_t at = last;
  for (std::size_t a = first; a < last && at == last; ++a)
    if (use[a] && std::abs(e[a]) == out.linf) at = a;
  double rank = at < last && sys.part.distributed() ? -static_cast<double>(sys.part.ranks->rank()) : (at < last ? 0.0 : -HUGE_VAL);
  reduce_maxima(sys, std::span<double>(&rank, 1));
  const bool mine = at < last && (!sys.part.distributed() || -static_cast<double>(sys.part.ranks->rank()) == rank);
  std::array<double, 5> place{};
  if (mine) {
    const Vec3 x = sys.points.nodes.position(at);
    place = {x[0], x[1], x[2], sys.location.empty() ? 0.0 : static_cast<double>(sys.location[at]), -sys.s[at]};
  }
  reduce_sums(sys, place);
  out.linf_at = {place[0], place[1], place[2]};
  out.linf_location = static_cast<int>(place[3]);
  out.linf_depth = place[4];
}

}  // namespace

ErrorNorms error_norms(const System& sys, const Vector& u, const std::function<double(const Vec3&)>& exact, double shift,
                       double min_depth) {
  const std::size_t n = sys.size();
  const auto& v = sys.points.volume;
  std::vector<double> e(n, 0.0), star(n, 0.0);
  std::vector<char> use(n, 0);
  for_each(n, [&](std::size_t a) {
    if (!sys.inside[a] || -sys.s[a] < min_depth) return;
    use[a] = 1;
    star[a] = exact(sys.points.nodes.position(a));
    e[a] = u[a] - star[a] - shift;
  });
  ErrorNorms out;
  out.exact_l2 = std::sqrt(owned_sum(sys, [&](std::size_t a) { return use[a] ? v[a] * star[a] * star[a] : 0.0; }));
  out.shift = shift;
  out.l1 = owned_sum(sys, [&](std::size_t a) { return use[a] ? v[a] * std::abs(e[a]) : 0.0; });
  out.l2 = std::sqrt(owned_sum(sys, [&](std::size_t a) { return use[a] ? v[a] * e[a] * e[a] : 0.0; }));
  out.linf = owned_max(sys, [&](std::size_t a) { return use[a] ? std::abs(e[a]) : 0.0; });
  out.points = static_cast<std::size_t>(owned_sum(sys, [&](std::size_t a) { return use[a] ? 1.0 : 0.0; }));
  locate_largest(sys, use, e, out);
  out.l2_relative = out.exact_l2 > 0.0 ? out.l2 / out.exact_l2 : 0.0;
  return out;
}

ErrorByLocation error_by_location(const System& sys, const Vector& u, const std::function<double(const Vec3&)>& exact, double shift) {
  // squared error, volume and points per location, then the total squared error
  std::array<double, 13> sums{};
  ErrorByLocation out;
  const auto [first, last] = sys.owned();
  for (std::size_t a = first; a < last; ++a) {  // serial: a fixed order of the sums
    if (!sys.inside[a]) continue;
    const std::size_t c = sys.location.empty() ? 0 : std::min<std::size_t>(sys.location[a], 3);
    const double e = u[a] - exact(sys.points.nodes.position(a)) - shift;
    sums[c] += sys.points.volume[a] * e * e;
    sums[4 + c] += sys.points.volume[a];
    sums[8 + c] += 1.0;
    sums[12] += sys.points.volume[a] * e * e;
  }
  reduce_sums(sys, sums);
  const double* squared = sums.data();
  const double* volume = sums.data() + 4;
  const double total = sums[12];
  for (std::size_t c = 0; c < 4; ++c) out.points[c] = static_cast<std::size_t>(sums[8 + c]);
  for (std::size_t c = 0; c < 4; ++c) {
    if (out.points[c] == 0) continue;
    out.rms[c] = std::sqrt(squared[c] / volume[c]);
    out.share[c] = total > 0.0 ? squared[c] / total : 0.0;
  }
  return out;
}

const char* location_name(int location) {
  static const char* names[] = {"interior", "face", "edge", "corner"};
  return names[std::clamp(location, 0, 3)];
}

double mean_difference(const System& sys, const Vector& u, const std::function<double(const Vec3&)>& exact, double min_depth) {
  const auto& v = sys.points.volume;
  auto use = [&](std::size_t a) { return sys.inside[a] && -sys.s[a] >= min_depth; };
  const double vol = owned_sum(sys, [&](std::size_t a) { return use(a) ? v[a] : 0.0; });
  if (!(vol > 0.0)) throw ParameterError("no point of the domain is deeper than " + format_number(min_depth));
  return owned_sum(sys, [&](std::size_t a) { return use(a) ? v[a] * (u[a] - exact(sys.points.nodes.position(a))) : 0.0; }) / vol;
}

std::vector<double> boundary_values(const System& sys, const Vector& u, double t) {
  Vector out = u;
  for_each(sys.size(), [&](std::size_t a) {
    if (sys.layer[a] == 0.0 || sys.fixed[a]) return;
    const double depth = -sys.s[a];
    const BoundaryCondition& bc = sys.condition(sys.region[a]);
    if (bc.kind == BoundaryKind::value) return;
    const Flux f = flux_at(sys, a, u[a], t, depth);
    out[a] = u[a] + depth * f.g / sys.kappa[a];
  });
  return out;
}

}  // namespace nlgeo
