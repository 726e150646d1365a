// Verification studies of the paper's examples and of 3D problems with exact solutions
// (docs/design.md section 7). Each study runs a refinement sequence and returns one record per run with
// its errors and the observed orders against the previous run; `nlgeo verify` prints them and the
// tests assert the orders on the coarse end.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/nonlocal/problem.hpp>
#include <nlgeo/nonlocal/solver.hpp>

namespace nlgeo {

/// One run of a verification study: its parameters, errors and observed orders.
struct VerifyRecord {
  /// The series: "example1" .. "example3", "<shape>-<data>" (verify_3d, e.g. "ball-robin") or
  /// "<mesh>-<normals>" (verify_mesh).
  std::string example;
  /// The formulation's name (to_string(Formulation), e.g. "vc-local").
  std::string formulation;
  /// What the error is measured against ("u": the local solution; "u_eps": the formulation's
  /// δ → 0 limit; "u_exact": a manufactured solution).
  std::string reference = "u";
  /// A short label of the variant (layer kind, options) to tell runs of one example apart.
  std::string variant;
  /// Spatial dimension of the problem.
  int dimension = 1;
  /// @var epsilon
  /// Layer / interface width ε, world units (Example 1: the paper's ε, e.g. the Gaussian's width for csr-sph).
  /// @var delta
  /// Horizon δ, world units.
  /// @var h
  /// Grid spacing, world units.
  double epsilon = 0.0, delta = 0.0, h = 0.0;
  /// Whether the interior stencil's second moment was corrected (ProblemSpec::moment_correction).
  bool moment_correction = true;
  /// Points of the discrete system.
  std::size_t points = 0;
  /// @var l1
  /// Volume-weighted L1 error against `reference` (ErrorNorms::l1).
  /// @var l2
  /// Volume-weighted L2 error (ErrorNorms::l2).
  /// @var linf
  /// Largest pointwise error (ErrorNorms::linf).
  double l1 = 0.0, l2 = 0.0, linf = 0.0;
  /// L2 error over points deeper than max(ε, δ) (away from the layer); −1 when not measured.
  double l2_interior = -1.0, linf_boundary = -1.0;  ///< L∞ error of the boundary values reconstructed on Γ; −1 when not measured.
  /// @var order_l1
  /// Observed order log(e_prev/e)/log(δ_prev/δ) of l1 against the previous run of the same series
  /// (same example, formulation, reference, variant and moment correction); 0 for the first.
  /// @var order_l2
  /// Observed order of l2, as order_l1.
  /// @var order_linf
  /// Observed order of linf, as order_l1.
  double order_l1 = 0.0, order_l2 = 0.0, order_linf = 0.0;
  /// 3D studies: the error by where the point is (interior, face, edge, corner).
  ErrorByLocation by_location;
  /// CG iterations of the steady solve's last linear solve (0 for transient runs).
  int iterations = 0;
  /// Time steps of a transient run (Example 3; 0 otherwise).
  long steps = 0;
  /// The solvability constant c of eq. (22b) (0 unless pure Neumann).
  double neumann_c = 0.0;
  /// Wall-clock time of the run (build, solve and error measurement), seconds.
  double seconds = 0.0;
};

/// Example 1 (1D, −u'' = 2 on (0, 1), u'(0) = 1, u'(1) = −1, u = x − x²): for each ε, δ = ε ·
/// delta_over_eps and h = δ · h_over_delta. Formulations vc-local (constant layer on (0, ε)),
/// csr-sph (Gaussian W, one-sided) and ddm (φ = min(x/ε, (1 − x)/ε, 1), source weight 1). Errors
/// modulo the constant fixed on the interior (x ∈ (ε + δ, 1 − ε − δ)), against u and against the
/// formulation's δ → 0 solution u^ε where it is known in closed form.
std::vector<VerifyRecord> verify_example1(const std::vector<double>& epsilons, double delta_over_eps = 0.25, double h_over_delta = 0.25);

/// Example 2 (2D unit disc, Robin g = −α(u − u∞) with α = 1, kernel 12/π r(1 − r) (the paper's 6/π
/// renormalised to eq. 1), layer 2(1 − r) on (0, ε)) with the manufactured harmonic u* = eˣ cos y
/// (u∞ = u* + ∂ₙu*): δ = ε, h = δ / 4, for each δ; the "-refined" series take h = δ²/(4 δ₀) (δ/h
/// growing) on the first three δ.
std::vector<VerifyRecord> verify_example2(const std::vector<double>& deltas);

/// Example 3 (1D transient u_t = u_xx + r, r = 2g = 0.8, ∂u/∂x = g at 0 and −g at 1, u(0) = ũ(0.5),
/// run to steady state by explicit Euler with dt = auto): quintic kernel, δ = ε, h = α ε, DDM
/// (φ clamp, ψ = φ(x) + φ(y)) and SPH (Cleary–Monaghan on (−ε, 1 + ε)), each with the moment
/// correction on and off. L1 error against ũ + c, c matching the masses.
std::vector<VerifyRecord> verify_example3(const std::vector<double>& epsilons, const std::vector<double>& alphas);

/// 3D: ball of radius 0.5 (or a torus R = 0.35, r = 0.15) with u* = sin(2x) + z cos(3y) + x y, Robin
/// α = 1 or pure Neumann data, δ = ε = 3h, for each h. `variant` selects the boundary treatment:
/// "consistent" (the default formulation), "constant" (point-sampled constant layer on (0, ε) over
/// full cells at the nodes inside Ω: the paper's eq. 11 as is), "constant-cell" (cell-averaged),
/// "smooth-cell-jacobian" (1 − cos 2πr layer, cell-averaged, divided by the curvature Jacobian),
/// and ablations of the default: "consistent-only" (no cut cells, no tangential correction),
/// "consistent-cut" (cut cells, no tangential correction).
std::vector<VerifyRecord> verify_3d(const std::string& shape, const std::string& data, const std::string& variant,
                                    const std::vector<double>& spacings, bool moment_correction = true);

/// The shapes of verify_3d: "ball" (radius 0.5), "torus" (R = 0.6, r = 0.3), "box" (1 × 0.8 × 0.7),
/// "cylinder" (radius 0.4, height 0.8), and "box-turned", "cylinder-turned": the same turned off
/// the grid axes. @throw ParameterError for another name.
std::unique_ptr<AnalyticShape> verification_shape(const std::string& name);

/// 3D on a bundled mesh (data/meshes/NAME): the manufactured u* of verify_3d with Robin data
/// (α = 1, u∞ = u* + ∇u*·n) read with the facets' own normals (`normals` = "face": u* is then the
/// polyhedron's exact solution), the interpolated corner normals ("smooth", creases above 30°
/// kept), or the smooth surface through the vertices with its own s, n and p ("surface": u* is
/// then that surface's exact solution), exact distances from the mesh, δ = ε = 3h, for each h; the crease patches split the
/// layer near sharp edges. `variant` "consistent" or "consistent-unsplit" (one closest point per
/// row). @throw InputError when the mesh cannot be read.
std::vector<VerifyRecord> verify_mesh(const std::string& mesh_file, const std::string& normals, const std::string& variant,
                                      const std::vector<double>& spacings);
/// The same on a mesh in memory, named `name` in the records.
std::vector<VerifyRecord> verify_mesh(const TriangleMesh& mesh, const std::string& name, const std::string& normals,
                                      const std::string& variant, const std::vector<double>& spacings);

/// The 3D studies' manufactured Robin problem (vc-local, default treatment, quintic kernel) at grid
/// spacing h with δ = ε = 3h: source −Δu*, α = 1, u∞ = u* + ∇u*·n with n the normal the data are
/// read with.
ProblemSpec manufactured_robin_spec(double h);

/// The 3D studies' manufactured solution u* = sin(2x) + z cos(3y) + x y at x (world units); see also
/// manufactured_gradient() and manufactured_laplacian().
double manufactured_u(const Vec3& x);
/// ∇u* of manufactured_u(): (2 cos(2x) + y, −3 z sin(3y) + x, cos(3y)).
Vec3 manufactured_gradient(const Vec3& x);
/// Δu* of manufactured_u(): −4 sin(2x) − 9 z cos(3y) (the studies' source is its negative).
double manufactured_laplacian(const Vec3& x);

/// Fills order_* of each record from the previous record with the same example, formulation,
/// reference, variant and moment correction.
void fill_orders(std::vector<VerifyRecord>& records);

}  // namespace nlgeo
