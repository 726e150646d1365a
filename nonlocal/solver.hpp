// Steady and transient solvers for a System (nonlocal/problem.hpp) and the diagnostics a user reads:
// mass, flux per boundary region, source total, errors against an exact solution.
//
// Every linear solve is preconditioned conjugate gradients on the symmetric form
//   M u = V (−L u + D u) = V b,
// V the point volumes, D ≥ 0 the implicit Robin/Newton diagonal: V_i L_ij is symmetric, so M is
// symmetric positive (semi-)definite. Pure Neumann problems are solved on the mean-zero subspace
// after the constant c of eq. (22b) makes the data compatible.
#pragma once

#include <array>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/problem.hpp>

namespace nlgeo {

/// A solver did not reach its tolerance (or a run blew up): the message says what was reached.
class ConvergenceError : public Error {
 public:
  using Error::Error;
};

/// How the free constant of a pure Neumann solution is fixed.
enum class NullspaceChoice {
  /// Volume-weighted mean over Ω equals `nullspace_value`.
  mean,
  /// Total mass Σ V_i u_i over Ω equals `nullspace_value`.
  mass,
};
/// Every NullspaceChoice, in the order their names are listed: the one list every reader accepts.
inline constexpr std::array kNullspaceChoices{NullspaceChoice::mean, NullspaceChoice::mass};

/// The name of `choice`: "mean" or "mass" (what parse_nullspace_choice() reads).
inline std::string to_string(NullspaceChoice choice) { return choice == NullspaceChoice::mean ? "mean" : "mass"; }
/// The nullspace rule named "mean" or "mass" (the spelling of to_string()).
/// @throw ParameterError for another name; the message lists the valid ones.
NullspaceChoice parse_nullspace_choice(const std::string& name);

/// The preconditioner of every conjugate-gradient solve.
enum class PreconditionerChoice {
  /// The diagonal of M: cheap per iteration, iterations ∝ 1/h (the condition number ∝ δ⁻²).
  jacobi,
  /// A geometric multigrid V-cycle (nonlocal/multigrid.hpp): iterations independent of h.
  multigrid,
  /// hypre BoomerAMG (nonlocal/amg_preconditioner.hpp) on the assembled nonlocal matrix. Builds
  /// with PETSc only (ParameterError otherwise).
  amg,
  /// hypre BoomerAMG on the 7-point surrogate the multigrid aggregates. Builds with PETSc only.
  amg_surrogate,
};
/// Every PreconditionerChoice, in the order their names are listed.
inline constexpr std::array kPreconditionerChoices{PreconditionerChoice::multigrid, PreconditionerChoice::jacobi, PreconditionerChoice::amg,
                                                   PreconditionerChoice::amg_surrogate};
/// The name of `choice`: "jacobi", "multigrid", "amg" or "amg-surrogate" (what parse_preconditioner_choice() reads).
inline std::string to_string(PreconditionerChoice choice) {
  switch (choice) {
    case PreconditionerChoice::jacobi:
      return "jacobi";
    case PreconditionerChoice::multigrid:
      return "multigrid";
    case PreconditionerChoice::amg:
      return "amg";
    case PreconditionerChoice::amg_surrogate:
      return "amg-surrogate";
  }
  return "?";
}
/// The preconditioner named "jacobi", "multigrid", "amg" or "amg-surrogate" (the spelling of to_string()). The name
/// is accepted in any build; a solve that uses an amg one throws ParameterError when PETSc is not available.
/// @throw ParameterError for another name; the message lists the valid ones.
PreconditionerChoice parse_preconditioner_choice(const std::string& name);

struct SolverOptions;

/// The matrix of one linear solve, M = V (σ + τ (−L + D)) on the free points.
struct LinearSystem {
  /// Mass coefficient σ ≥ 0 (0 for a steady solve, 1/dt for a time step).
  double sigma = 0.0, tau = 1.0;  ///< Operator coefficient τ > 0 (1 steady, θ of the time scheme).
  /// D per point (the implicit Robin/Newton diagonal).
  const std::vector<double>* diag = nullptr;
  /// Solve on the mean-zero subspace (pure Neumann: M is singular, its kernel the constants).
  bool project = false;
};

/// What one linear solve reached.
struct LinearSolveResult {
  /// Iterations carried out.
  int iterations = 0;
  /// ‖r‖ / ‖V b‖ reached.
  double residual = 0.0;
  /// The residual reached the tolerance (also true for a zero right side, after 0 iterations).
  bool converged = false;
  /// M was found not positive definite on the Krylov space.
  bool breakdown = false;
  /// Seconds of preconditioner set-up this solve spent (0 when reused).
  double setup_seconds = 0.0;
};

/// An engine that carries out the linear solves instead of the built-in CG: the MPI runs' PETSc
/// KSP (nonlocal/distributed.hpp). Every process of such a run calls solve with the same system
/// and data and receives the whole solution.
class LinearSolver {
 public:
  virtual ~LinearSolver() = default;
  /// Solves M x = V b for the free entries of x, starting from x; fixed entries of b are ignored
  /// and those of x returned as 0. options: tolerance, max_iterations, progress.
  virtual LinearSolveResult solve(const System& sys, const LinearSystem& m, const std::vector<double>& b, std::vector<double>& x,
                                  const SolverOptions& options) = 0;
  /// What it runs, for the report (e.g. "ksp-cg + hypre").
  virtual std::string method() const = 0;
  /// Bytes this process receives from the others per matrix product (the halo; 0 on one).
  virtual double halo_bytes() const { return 0.0; }
};

/// Options of solve_steady and of the linear solves of solve_transient.
struct SolverOptions {
  /// Relative residual ‖r‖ / ‖V b‖ to reach.
  double tolerance = 1e-10;
  /// The preconditioner of the built-in CG (ignored when `linear_solver` is set).
  PreconditionerChoice preconditioner = PreconditionerChoice::multigrid;
  /// CG iteration limit (0: 20 000).
  int max_iterations = 0;
  /// Pure Neumann problems: how the free constant of the solution is fixed.
  NullspaceChoice nullspace = NullspaceChoice::mean;
  /// The value the `nullspace` rule imposes: the volume-weighted mean of u over Ω, or its total mass Σ V_i u_i.
  double nullspace_value = 0.0;
  /// Outer (Newton/Picard) iterations for u-dependent or nonlocal data, and their tolerance on
  /// max |Δu| / (1 + max |u|).
  int max_outer_iterations = 50;
  /// Tolerance of the outer iteration on max |Δu| / (1 + max |u|).
  double outer_tolerance = 1e-10;
  /// Called after every CG iteration: stage "conjugate gradients", the iterations done, the
  /// relative residual ("residual") and as fraction the decades of it reached towards the
  /// tolerance (CG's are roughly evenly spaced). An exception thrown from it propagates out of
  /// the solve (interruption). Optional.
  ProgressFn progress;
  /// Estimate the preconditioned operator's extreme eigenvalues from CG's coefficients (a
  /// tridiagonal eigenproblem of the iteration count's size after the solve).
  bool estimate_spectrum = false;
  /// When set, every linear solve goes to it (and `preconditioner` is its business).
  std::shared_ptr<LinearSolver> linear_solver;
};

/// Extreme eigenvalues of the preconditioned operator (B M, B the Jacobi or multigrid
/// preconditioner), estimated from CG's own coefficients
/// (the Lanczos tridiagonal, at no extra operator applies): λ_max is accurate after a few
/// iterations, λ_min once CG has converged; their ratio estimates the condition number.
struct SpectrumEstimate {
  /// @var lambda_min
  /// Smallest Ritz value (0 when there were no iterations).
  /// @var lambda_max
  /// Largest Ritz value (0 when there were no iterations).
  /// @var condition
  /// lambda_max / lambda_min; +∞ when lambda_min ≤ 0, 0 when there were no iterations.
  double lambda_min = 0.0, lambda_max = 0.0, condition = 0.0;
  /// Iterations the estimate comes from (0: none).
  int ritz_values = 0;
};

/// How solve_steady got its solution.
struct SolveReport {
  /// CG iterations of the last linear solve.
  int iterations = 0;
  /// CG iterations summed over all outer iterations.
  int total_iterations = 0;
  /// Relative residual reached by the last linear solve.
  double residual = 0.0;
  /// The linear and outer iterations reached their tolerances (solve_steady throws ConvergenceError
  /// otherwise, so a returned report has it true).
  bool converged = false;
  /// Newton/Picard iterations (1 for a linear local problem).
  int outer_iterations = 0;
  /// Seconds spent setting the preconditioner up (multigrid hierarchy, BoomerAMG), summed over
  /// the outer iterations; included in the solve's time.
  double setup_seconds = 0.0;
  /// The solvability constant c of eq. (22b) subtracted from g̃ (0 unless pure Neumann).
  double neumann_c = 0.0;
  /// What solved it: "pcg-<preconditioner>" or the LinearSolver's method(), prefixed by "newton + "
  /// for nonlinear data or "picard + " for vc-nonlocal with Robin data.
  std::string method = "pcg-jacobi";
  /// With SolverOptions::estimate_spectrum, from the last linear solve.
  SpectrumEstimate spectrum;
};

/// The result of solve_steady.
struct Solution {
  /// u per point (fixed points hold their prescribed values; pure Neumann: fixed by the nullspace rule).
  std::vector<double> u;
  /// How it was obtained.
  SolveReport report;
};

/// Solves the steady problem at time t.
/// @throw ConvergenceError when CG or the outer iteration does not converge (message has the
///        iterations and residual reached); ParameterError for an incompatible pure Neumann
///        problem with the correction off (the source total, and the fix).
Solution solve_steady(const System& system, const SolverOptions& options = {}, double t = 0.0);

/// The time integration scheme of solve_transient, a θ-scheme: `explicit_euler` (forward Euler, first order in dt,
/// stable only below explicit_dt_limit()), `implicit_euler` (θ = 1: backward Euler, first order, unconditionally
/// stable) or `crank_nicolson` (θ = ½, second order in dt); the implicit ones solve one linear system per step.
enum class TimeScheme { explicit_euler, implicit_euler, crank_nicolson };
/// Every TimeScheme, in the order their names are listed.
inline constexpr std::array kTimeSchemes{TimeScheme::explicit_euler, TimeScheme::implicit_euler, TimeScheme::crank_nicolson};
/// The scheme named "explicit" (or "explicit-euler"), "implicit" (or "implicit-euler"), "crank-nicolson" (or "cn").
/// @throw ParameterError for another name; the message lists the valid ones.
TimeScheme parse_time_scheme(const std::string& name);
/// The name of `scheme`: "explicit", "implicit" or "crank-nicolson" (each read back by parse_time_scheme()).
inline std::string to_string(TimeScheme scheme) {
  switch (scheme) {
    case TimeScheme::explicit_euler:
      return "explicit";
    case TimeScheme::implicit_euler:
      return "implicit";
    case TimeScheme::crank_nicolson:
      return "crank-nicolson";
  }
  return "?";
}

/// Explicit Euler's stability limits at a state: 2 / λ̄ with λ̄ ≥ λ_max(−L + D) from 40 Lanczos
/// steps (the limit the solver enforces), and 2 / Gershgorin's bound (guaranteed, 1.5–2× smaller).
struct ExplicitDtLimits {
  double estimate = 0.0;    ///< 2 / λ̄, λ̄ the Lanczos estimate (never above Gershgorin's bound): the enforced limit.
  double gershgorin = 0.0;  ///< 2 / Gershgorin's bound of −L + D: guaranteed stable, pessimistic.
};

/// The limits at state u and time t (D linearised there). Costs 40 operator applies.
/// @throw ParameterError when u has the wrong size.
ExplicitDtLimits explicit_dt_limits(const System& system, const std::vector<double>& u, double t);

/// Options of solve_transient.
struct TransientOptions {
  /// Time integration scheme.
  TimeScheme scheme = TimeScheme::explicit_euler;
  /// Time step; ≤ 0: "auto" (0.9 of the explicit stability limit for explicit Euler; required > 0
  /// for the implicit schemes).
  double dt = 0.0;
  /// Initial time (of the state passed in).
  double t_start = 0.0;
  /// Final time (> t_start); dt is shortened so that a whole number of steps ends there.
  double t_end = 1.0;
  /// Allow an explicit dt above the stability limit (blow-up is then still detected).
  bool force = false;
  /// Stop early once max |u^{n+1} − u^n| / dt falls below this (0: never).
  double steady_tolerance = 0.0;
  /// Call `observer` every this many steps; 0: only at the first and last.
  int output_every = 0;
  /// Receives (step, t, u): at step 0 (t_start), every output_every steps, at the last step and
  /// when the run stops steady. Optional.
  std::function<void(long step, double t, const std::vector<double>& u)> observer;
  /// Called after every step: stage "time stepping", the steps done of those planned and the time
  /// ("t"). An exception thrown from it propagates (interruption). Optional.
  ProgressFn progress;
  /// Linear solves of the implicit schemes.
  SolverOptions linear{};
  /// explicit_dt_limits at the initial state and t_start, when the caller has them already (the
  /// frame count of an auto dt): not estimated again. Empty: solve_transient estimates them.
  std::optional<ExplicitDtLimits> limits{};
};

/// What solve_transient did.
struct TransientReport {
  /// Steps taken (fewer than planned when it stopped steady).
  long steps = 0;
  /// Time reached.
  double t = 0.0;
  /// The time step used (after fitting a whole number of steps into [t_start, t_end]).
  double dt = 0.0;
  /// 2 / λ̄, λ̄ ≥ λ_max(−L + D) estimated by Lanczos (explicit_dt_limit): explicit Euler is stable
  /// below it. And 2 / Gershgorin's bound, the guaranteed but pessimistic limit (1.5–2× smaller).
  double dt_limit = 0.0;
  /// 2 / Gershgorin's bound (see dt_limit).
  double dt_limit_gershgorin = 0.0;
  /// Σ V_i u_i over the points inside Ω at t_start (fixed values applied).
  double mass_initial = 0.0;
  /// The same at the final time.
  double mass_final = 0.0;
  /// CG iterations summed over the steps (implicit schemes; 0 for explicit Euler).
  long linear_iterations = 0;
  /// The run stopped early because the change fell below TransientOptions::steady_tolerance.
  bool reached_steady = false;
  /// c of eq. (22b) at the last step (pure Neumann with the correction on).
  double neumann_c = 0.0;
};

/// The explicit Euler stability limit 2 / λ̄ at u = 0, t = 0: λ̄ the largest Ritz value of 40
/// Lanczos steps on −L + D (V inner product, a fixed start) plus its residual bound and 1%, or
/// Gershgorin's bound when that is smaller. Gershgorin alone is 1.5–2× pessimistic (bench stress
/// measures both against the dense spectrum); the blow-up detector still guards every run.
double explicit_dt_limit(const System& system);

/// Advances u (one value per point; fixed points are overwritten by their values) from t_start to
/// t_end. @throw ParameterError for an explicit dt above the limit (unless forced) or a
/// non-positive implicit dt; ConvergenceError on blow-up (non-finite values or growth beyond
/// 1e10 × the initial scale) with the step number, or when a linear solve fails.
TransientReport solve_transient(const System& system, std::vector<double>& u, const TransientOptions& options);

/// Mass, flux per region and the source total for u at time t (after any c correction).
struct Diagnostics {
  /// Σ_{Ω} V_i u_i.
  double mass = 0.0;
  /// Σ_i V_i ζ^b_i g̃_i(u) per region id, the boundary flux into Ω (negative: leaving).
  std::vector<double> region_flux;
  /// Σ_i V_i w_i f_i.
  double source_total = 0.0;
  /// −c Σ V ζ^b, the correction's contribution (0 unless pure Neumann with the correction on).
  double correction_total = 0.0;
  /// Per region id, the flux from its fixed-value collar χ into Ω: Σ_{i free} V_i (L(χu) −
  /// u L(χ))_i, which is Σ_{i free, j ∈ χ} V_i a_ij (u_j − u_i) (0 for regions without values).
  std::vector<double> collar_flux;
  /// source_total + correction_total + Σ region_flux + Σ collar_flux: the net rate of change of
  /// mass (0 at a steady state, up to the solver tolerance).
  double balance = 0.0;
  /// Σ V ζ^b over the flux-carrying layer (≈ |Γ|).
  double layer_sum = 0.0;
  /// The gross exchange: the sum of the absolute values of the terms `balance` adds (each row's
  /// boundary flux, face term and source, the correction, each region's collar flux). Round-off
  /// in `balance` is a multiple of machine epsilon times it, so balance / gross is a relative
  /// balance even where the terms cancel (a flux into one face and out of another).
  double gross = 0.0;
};
/// Mass, boundary flux per region, collar flux, source total and heat balance of the state u at time t.
/// In a distributed build every rank calls it and receives the global sums.
/// @param system the discrete problem u belongs to.
/// @param u one value per point of `system` (fixed points hold their prescribed values), e.g. Solution::u.
/// @param t the time the boundary data and sources are evaluated at (0 for a steady problem).
/// @param neumann_c the solvability constant c of eq. (22b) the solve subtracted (SolveReport::neumann_c or
///        TransientReport::neumann_c); 0 when there was none.
/// @return the totals; Diagnostics::balance is 0 at a steady state up to the solver's tolerance times
///         Diagnostics::gross.
Diagnostics diagnose(const System& system, const std::vector<double>& u, double t, double neumann_c = 0.0);

/// Volume-weighted error norms over the points inside Ω: ∫|e|, (∫e²)^½, max|e| of
/// e = u − u* − shift.
struct ErrorNorms {
  /// @var l1
  /// ∫|e| ≈ Σ V_i |e_i|.
  /// @var l2
  /// (∫e²)^½ ≈ (Σ V_i e_i²)^½.
  /// @var linf
  /// max |e_i|.
  double l1 = 0.0, l2 = 0.0, linf = 0.0;
  /// (∫u*²)^½ over the same points.
  double exact_l2 = 0.0, l2_relative = 0.0;  ///< l2 / exact_l2 (0 when u* vanishes there).
  /// The shift subtracted from u (as passed).
  double shift = 0.0;
  /// Points counted: inside Ω and deeper than min_depth (all ranks).
  std::size_t points = 0;
  /// Where |e| = linf: the point's position, its location class (System::location: 0 interior,
  /// 1 face, 2 edge, 3 corner) and its depth −s (negative outside Γ, for a cut cell), so that a
  /// user can find it. The first such point in point order (the lowest rank's in a distributed
  /// build).
  Vec3 linf_at{0.0, 0.0, 0.0};
  /// System::location of that point (0 interior, 1 face, 2 edge, 3 corner).
  int linf_location = 0;
  /// Its depth −s, world units (negative outside Γ).
  double linf_depth = 0.0;
};
/// The volume-weighted L1, L2 and L∞ norms of e = u − u* − shift over the points inside Ω, with where the
/// largest error is. In a distributed build every rank calls it and receives the global norms.
/// @param system the discrete problem u belongs to.
/// @param u one value per point of `system`, e.g. Solution::u.
/// @param exact the exact solution u*(x), x in world units; called once per point counted, from worker threads
///        (it must be thread-safe).
/// @param shift a constant subtracted from u (pure Neumann: e.g. mean_difference(), the constant u is known up to).
/// @param min_depth only points deeper than this (≥ 0) count, e.g. to measure away from the layer.
/// @return the norms; all zero (and ErrorNorms::points 0) when no point is deep enough.
ErrorNorms error_norms(const System& system, const std::vector<double>& u, const std::function<double(const Vec3&)>& exact,
                       double shift = 0.0, double min_depth = 0.0);

/// The error where it lives: RMS of u − u* − shift over the points of Ω by System::location
/// (interior, face, edge, corner), and each class's share of the squared L2 error (−1 for a class
/// with no points).
struct ErrorByLocation {
  /// Per class: volume-weighted RMS (Σ V e² / Σ V)^½; −1 without points.
  std::array<double, 4> rms{-1.0, -1.0, -1.0, -1.0};
  /// Per class: its Σ V e² over the total (0 when the total is 0); −1 without points.
  std::array<double, 4> share{-1.0, -1.0, -1.0, -1.0};
  /// Per class: points inside Ω (all ranks).
  std::array<std::size_t, 4> points{0, 0, 0, 0};
};
/// The error u − u* − shift over the points inside Ω, split by System::location (interior, face, edge, corner).
/// In a distributed build every rank calls it and receives the global values.
/// @param system the discrete problem u belongs to; without locations every point counts as interior.
/// @param u one value per point of `system`, e.g. Solution::u.
/// @param exact the exact solution u*(x), x in world units.
/// @param shift a constant subtracted from u (as for error_norms()).
/// @return per class the RMS, the share of the squared L2 error and the point count (−1 for a class with no points).
ErrorByLocation error_by_location(const System& system, const std::vector<double>& u, const std::function<double(const Vec3&)>& exact,
                                  double shift = 0.0);
/// "interior", "face", "edge", "corner".
const char* location_name(int location);

/// Volume-weighted mean of u − u* over the points of Ω deeper than min_depth: the constant a
/// solution known up to a constant is compared modulo.
double mean_difference(const System& system, const std::vector<double>& u, const std::function<double(const Vec3&)>& exact,
                       double min_depth = 0.0);

/// u(p) reconstructed at each point's closest boundary point from the point value and the
/// boundary data (u + d g/κ along the inward normal); points without a layer keep u.
std::vector<double> boundary_values(const System& system, const std::vector<double>& u, double t);

}  // namespace nlgeo
