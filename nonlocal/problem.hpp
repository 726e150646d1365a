// A volume-constrained nonlocal diffusion problem on a domain Ω given by a signed distance field,
// discretised on a uniform grid (paper sections 3.3–3.7, docs/design.md sections 2 and 6):
//
//   u_t − L_δ u = ζ^b(x) g̃(x, u) + w(x) f(x, t)   at the free points,   u = h(x, t) in value collars,
//
// with L_δ the operator of nonlocal/stencil_operator (ψ = κ_i + κ_j, or κ_i φ_i + κ_j φ_j for DDM)
// and ζ^b a boundary layer that turns boundary data into a volumetric source. `build_system`
// samples the geometry at the grid points and builds everything a solver needs; `nonlocal/solver`
// solves it.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlgeo/geometry/boundary_layer.hpp>
#include <nlgeo/geometry/progress.hpp>
#include <nlgeo/geometry/surface_query.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>
#include <nlgeo/nonlocal/collective.hpp>
#include <nlgeo/nonlocal/kernels.hpp>
#include <nlgeo/nonlocal/stencil_operator.hpp>

namespace nlgeo {

class AnalyticShape;

/// How boundary data enter the equation.
enum class Formulation {
  /// Eq. (11): −L_δ u = ζ^b_ε(d_Γ) g̃ + f on Ω, g̃(x) = g(p(x)).
  vc_local,
  /// Eq. (14b): the flux source ζ^b_ε(d_Γ) m_μ(x) ∫_Ω K_μ(|x − y|) g̃(y) dy, a local average of g̃.
  vc_nonlocal,
  /// Eq. (18)–(20): ψ = φ_ε(x) + φ_ε(y), ζ^b_ε = |∇φ_ε|, source weight φ_ε or 1.
  ddm,
  /// Eq. (16b): ζ^b = n·∇φ with φ = χ_Ω smoothed by the SPH kernel W_ε (one-sided: 2 W̄_ε(d), W̄ the
  /// kernel's 1D marginal), g̃(x) = g at x itself (no closest point).
  csr_sph,
  /// Cleary–Monaghan SPH (eq. 8a): the plain quadrature of L_δ on points filling Ω extended by ε
  /// beyond Γ (Example 3's (−ε, 1 + ε)), flux source W̄_ε(s) g two-sided, volume source on Ω only.
  sph,
};
/// Every Formulation, in the order their names are listed: the one list every reader accepts.
inline constexpr std::array kFormulations{Formulation::vc_local, Formulation::vc_nonlocal, Formulation::ddm, Formulation::csr_sph,
                                          Formulation::sph};

/// Parses "vc-local" | "vc-nonlocal" | "ddm" | "csr-sph" | "sph". @throw ParameterError otherwise.
Formulation parse_formulation(const std::string& name);
/// The name parse_formulation() reads for `formulation` ("vc-local", "vc-nonlocal", "ddm", "csr-sph", "sph").
inline std::string to_string(Formulation formulation) {
  switch (formulation) {
    case Formulation::vc_local:
      return "vc-local";
    case Formulation::vc_nonlocal:
      return "vc-nonlocal";
    case Formulation::ddm:
      return "ddm";
    case Formulation::csr_sph:
      return "csr-sph";
    case Formulation::sph:
      return "sph";
  }
  return "?";
}

/// Boundary layer ζ^b of the vc-local and vc-nonlocal formulations.
enum class LayerChoice {
  /// ζ^b_ε(d) from a geometry LayerKernel (constant on (0, σε), smooth 1 − cos 2πr), point-sampled
  /// or cell-averaged.
  kernel,
  /// ζ^b_i over the rows the volume constraint truncates: the flux of the signed distance the row
  /// loses (what its missing neighbours, and the missing parts of cut cells, would contribute on
  /// the full grid, each weighed by (κ_i + κ_j − ψ_ij V_j/h^d)/κ̄_ij; nonlocal/consistent_layer),
  /// split by face near edges and corners. It sums to ∫_Γ 1 with the curvature built in and puts
  /// the data where the operator lost its flux; with cut cells, the tangential correction and the
  /// boundary-value reconstruction it makes the 3D error second order (docs/results.md, "Ball and torus").
  consistent,
};
/// Every LayerChoice, in the order their names are listed.
inline constexpr std::array kLayerChoices{LayerChoice::consistent, LayerChoice::kernel};

/// The layer choice named "kernel" or "consistent" (the spelling of to_string()).
/// @throw ParameterError for another name; the message lists the valid ones.
LayerChoice parse_layer_choice(const std::string& name);
/// The name of `choice`: "kernel" or "consistent" (what parse_layer_choice() reads).
inline std::string to_string(LayerChoice choice) { return choice == LayerChoice::kernel ? "kernel" : "consistent"; }

/// Kind of boundary condition on a region of Γ (paper eq. 3, docs/design.md section 2: κ ∂u/∂n = g).
enum class BoundaryKind {
  /// κ ∂u/∂n = g(p, n, t).
  flux,
  /// κ ∂u/∂n = −α (u − u∞(p, t)), α > 0: implicit (a positive diagonal), keeps the system definite.
  robin,
  /// u = h(x, t): a volume constraint on the collar of grid points outside Ω within δ of Γ.
  value,
  /// κ ∂u/∂n = g(p, n, u) with its derivative dg/du (Newton).
  nonlinear,
};

/// "flux" | "robin" | "value" | "nonlinear".
inline std::string to_string(BoundaryKind kind) {
  switch (kind) {
    case BoundaryKind::flux:
      return "flux";
    case BoundaryKind::robin:
      return "robin";
    case BoundaryKind::value:
      return "value";
    case BoundaryKind::nonlinear:
      return "nonlinear";
  }
  return "?";
}

/// Boundary data on one region (index = region id of the DistanceField's SurfacePoint).
struct BoundaryCondition {
  /// Which condition this is; only the members its comments name for that kind are read.
  BoundaryKind kind = BoundaryKind::flux;
  /// flux: g(p, n, t).
  std::function<double(const Vec3& p, const Vec3& n, double t)> flux;
  /// flux: g does not vary along Γ (nor in time): closest points are then not needed for it.
  bool flux_is_constant = false;
  /// robin: α > 0 and u∞(p, n, t) at the closest boundary point p with its outward normal n
  /// (a solar load or an ambient that depends on the facing).
  double alpha = 0.0;
  /// robin: the ambient value u∞(p, n, t).
  std::function<double(const Vec3& p, const Vec3& n, double t)> ambient;
  /// value: h(x, n, t) at the collar point x, n the outward normal of its closest boundary point.
  std::function<double(const Vec3& x, const Vec3& n, double t)> value;
  /// nonlinear: g(p, n, u).
  std::function<double(const Vec3& p, const Vec3& n, double u)> nonlinear;
  /// nonlinear: ∂g/∂u(p, n, u), for Newton's linearisation (g decreasing in u keeps it definite).
  std::function<double(const Vec3& p, const Vec3& n, double u)> nonlinear_derivative;
};

/// Everything that defines the continuous model and its discretisation.
struct ProblemSpec {
  /// How boundary data enter the equation.
  Formulation formulation = Formulation::vc_local;
  /// Grid spacing h, world units (> 0).
  double spacing = 0.0;
  /// Horizon δ, world units (δ > h).
  double horizon = 0.0;
  /// Interaction kernel ζ, by its nonlocal/kernels name.
  std::string kernel = "quintic";
  /// Options of that kernel (make_kernel).
  KernelOptions kernel_options{};
  /// Rescale the interior stencil so its discrete second moment is exact (asymptotic compatibility).
  bool moment_correction = true;

  /// Layer of vc-local / vc-nonlocal.
  LayerChoice layer = LayerChoice::consistent;
  /// ζ^b kernel, width ε and support σ (units of ε) when layer == kernel; ε is also the DDM, CSR and
  /// SPH interface width. ε ≤ 0 means ε = δ.
  LayerKernel layer_kernel = LayerKernel::constant;
  /// Layer / interface width ε, world units (≤ 0: ε = δ).
  double epsilon = 0.0;
  /// Support σ of the constant layer kernel, in units of ε.
  double sigma = 1.0;
  /// Average ζ^b_ε(s) over each grid cell (s linear across the cell) instead of sampling it at the
  /// node: with ε ∝ h a point sample's quadrature error does not shrink.
  bool cell_average = false;
  /// Cut-cell volumes V_i = |cell_i ∩ Ω| (from s and n, Γ planar across the cell) for vc-local,
  /// vc-nonlocal and csr-sph, so the points' cells tile Ω instead of a staircase: cells whose centre
  /// lies just outside but overlap Ω become points too. Value regions keep full cells.
  bool cut_cells = true;
  /// Divide the layer by the curvature Jacobian |J(p, −d)| (section 3.3, last paragraph).
  bool jacobian = false;
  /// Consistent layer: scale the coefficient of truncated rows so their tangential second moment
  /// is exact (ψ_ij = c_i κ_i + c_j κ_j), removing the layer's O(δ) deficit of diffusion along Γ.
  bool tangential_correction = true;
  /// Consistent layer on a Γ with known faces (box, cylinder): split each row's layer by the faces
  /// its horizon reaches, each carrying its own data (nonlocal/consistent_layer), and correct the
  /// tangential moment only along every face a row sees. Off: one closest point per row.
  bool face_split = true;
  /// Evaluate u-dependent data (Robin, nonlinear) at the boundary value reconstructed from the
  /// point's value along the normal, u(p) ≈ u + d g/κ, instead of at the point itself: removes the
  /// O(ε) error of g(u(x)) ≠ g(u(p)).
  bool reconstruct_boundary_value = true;
  /// vc formulations: a pair of points within δ interacts only when the segment between them stays
  /// in Ω (s ≤ 0 along it, or no higher than at its ends): points across a gap of the outside
  /// narrower than δ, or around a re-entrant corner, do not exchange heat through the void. A cut
  /// pair is a missing neighbour of both rows (their layers and tangential moments count it so).
  bool line_of_sight = true;

  /// DDM: the phase field φ_ε.
  PhaseField phase = PhaseField::clamp;
  /// DDM: weight the volume source by φ_ε (true) or by the indicator of Ω (false).
  bool source_weight_phase = true;

  /// vc-nonlocal: averaging kernel K (an SPH kernel name) and its support μ (≤ 0: μ = δ).
  std::string averaging_kernel = "quintic";
  /// vc-nonlocal: support μ of the averaging kernel, world units (≤ 0: μ = δ).
  double mu = 0.0;

  /// κ(x) > 0; empty: κ ≡ 1.
  std::function<double(const Vec3&)> kappa;
  /// Volumetric source f(x, t); empty: 0.
  std::function<double(const Vec3&, double t)> source;
  /// Boundary data per region id; region ids at or beyond the end use the last entry.
  std::vector<BoundaryCondition> boundary;
  /// Pure Neumann problems: subtract c ζ^b (eq. 22b) so the discrete source sums to zero.
  bool neumann_correction = true;
};

/// The domain: a signed distance field and what the grid needs to cover it.
struct Domain {
  /// The signed distance (s < 0 inside Ω), not owned: it must outlive build_system (or the SystemBuilder reading it).
  const DistanceField* field = nullptr;
  /// Spatial dimension of the problem: 1, 2 or 3.
  int dimension = 3;
  /// Box containing Ω, world space; the covering grid is built around it (covering_grid).
  BoundingBox bounds;
  /// Principal curvatures at the closest point, used by the `jacobian` option only (empty: the
  /// Jacobian is 1).
  std::function<std::array<double, 2>(const Vec3&)> principal_curvatures;
  /// Ω is convex (analytic_domain() says so for the convex shapes): no segment between two of its
  /// points leaves it, so the line-of-sight test has nothing to cut and is skipped.
  bool convex = false;
};

/// A share of a point's boundary layer carried by a face other than its nearest one (near edges
/// and corners, nonlocal/consistent_layer): ζ, and where and how that face's data are read.
struct FaceTerm {
  std::size_t point = 0;        ///< The point (row) whose layer this share belongs to.
  double layer = 0.0;           ///< The share ζ carried by this face, in the units of System::layer.
  Vec3 closest{0.0, 0.0, 0.0};  ///< Foot point on the face where its data are read, world space.
  Vec3 normal{0.0, 0.0, 0.0};   ///< Outward unit normal of the face at that foot point.
  int region = 0;               ///< Boundary region of the face (selects its BoundaryCondition).
  /// Distance to the face over which u(p) is reconstructed (0 when reconstruction is off).
  double depth = 0.0;
};

/// The discrete problem: points, geometry samples, operator, layer, data.
struct System {
  /// The specification the system was built from (a copy).
  ProblemSpec spec;
  /// Spatial dimension d: 1, 2 or 3.
  int dimension = 3;
  /// The layer / interface width ε in use, world units: spec.epsilon, or δ when that is ≤ 0.
  double epsilon = 0.0;
  /// The interaction kernel ζ made from spec.kernel and spec.kernel_options.
  Kernel kernel{KernelKind::quintic, 3};
  /// The shared interior stencil (spacing h, horizon δ, moment correction).
  Stencil stencil;
  /// The points (grid nodes kept by the formulation) and their volumes V_i; all per-point arrays
  /// below are aligned with them.
  PointSet points;
  /// Per point: signed distance s, world units, negative inside Ω (from one query each).
  std::vector<double> s;
  /// Per point: outward unit normal at its closest boundary point (for a split layer, its nearest face's).
  std::vector<Vec3> normal;
  /// Per point: closest point on Γ, world space, where its boundary data are read.
  std::vector<Vec3> closest;
  /// Per point: region of that closest point (index into spec.boundary via condition()).
  std::vector<int> region;
  /// Per point: 1 for a fixed point (a value collar: its value is prescribed, not solved), else 0.
  std::vector<char> fixed;
  /// Number of fixed points of the whole system (all ranks).
  std::size_t fixed_count = 0;
  /// Where each point is: 0 no part of Γ within δ, 1 one face within δ, 2 two (an edge), 3 three
  /// or more (a corner). Without known faces (smooth shapes, meshes): 0 or 1 by the distance.
  std::vector<std::uint8_t> location;
  /// Points inside Ω (s < 0): where errors, mass and the volume source count.
  std::vector<char> inside;
  /// κ per point (1 when unset); ψ coefficient per point (κ, or κ φ for DDM).
  std::vector<double> kappa;
  /// The operator L_δ on the points (ψ from κ, or κ φ for DDM, scaled by layer_scale; cut pairs
  /// left out). Owned by the system.
  std::unique_ptr<StencilOperator> op;
  /// Tangential moment correction c_i of each row (1 away from Γ or when off).
  std::vector<double> layer_scale;
  /// Fixed-point passes the tangential correction took (0 when it did not run).
  int tangential_passes = 0;
  /// ζ^b per point (0 away from Γ, at fixed points and on value regions).
  std::vector<double> layer;
  /// Source weight w per point: 1 (vc, csr-sph), φ_ε or the indicator of Ω (DDM), the indicator of
  /// Ω (SPH); 0 at fixed points.
  std::vector<double> source_weight;
  /// Distance d_i used to reconstruct u(p) from u_i (0 when reconstruction is off).
  std::vector<double> reconstruction_depth;
  /// @var has_robin
  /// Some point or face term carries a Robin layer (on any rank).
  /// @var has_nonlinear
  /// Some point or face term carries a nonlinear layer (on any rank): the steady solve uses Newton.
  /// @var has_value
  /// The system has fixed points (fixed_count > 0).
  /// @var pure_neumann
  /// No Robin, nonlinear or value data: u is determined up to a constant (SolverOptions::nullspace
  /// fixes it) and the data must be compatible (ProblemSpec::neumann_correction).
  bool has_robin = false, has_nonlinear = false, has_value = false, pure_neumann = true;
  /// vc-nonlocal averaging, CSR over the points: the entries of point a are average_begin[a] ..
  /// average_begin[a + 1] − 1 (none for a point without layer). Size n + 1; empty for the other
  /// formulations.
  std::vector<std::int64_t> average_begin;
  /// Neighbour (point index, inside Ω and within μ) of each averaging entry.
  std::vector<std::int32_t> average_index;
  /// Weight m_μ K_μ V_j of each averaging entry, normalised so each point's weights sum to 1.
  std::vector<double> average_weight;
  /// The layer's shares on the other faces of points near edges and corners, in point order.
  std::vector<FaceTerm> face_terms;
  /// Σ_i V_i ζ^b_i over the free points, face terms included (≈ |Γ| of the Neumann/Robin part).
  double layer_sum = 0.0;
  /// Robin and nonlinear rows whose layer weight came out negative (Γ unresolved by δ: walls
  /// thinner than the horizon, slivers): their count and Σ V |ζ|, before they were set to 0.
  std::size_t negative_layer_points = 0;
  /// Σ V |ζ| over those rows, world units^(d−1).
  double negative_layer_weight = 0.0;
  /// Depth of the deepest point (the part's inradius on the grid).
  double max_depth = 0.0;
  /// Neighbour pairs within δ whose segment leaves Ω (ProblemSpec::line_of_sight), sorted, each
  /// with its mirror; the operator leaves them out. `sight_tests`: the pairs whose segment had to
  /// be traced (the others are inside the balls of radius |s| about their ends).
  std::vector<CutPair> cut_pairs;
  /// Pairs whose segment had to be traced (not covered by the balls about its ends).
  std::int64_t sight_tests = 0, sight_queries = 0;  ///< Distance-field queries those traces made.
  /// Whether the pair (a, b) is cut.
  bool cut(std::size_t a, std::size_t b) const;

  /// Wall time of each stage of build_system, in order.
  std::vector<std::pair<std::string, double>> stage_seconds;
  /// The points this process owns (all of them but in a distributed MPI build). The counts and
  /// sums above (fixed_count, layer_sum, max_depth, ...) are the whole system's on every rank.
  PointPart part;

  /// Number of points this process holds (owned and halo): the length of every per-point array.
  std::size_t size() const { return points.size(); }
  /// The rows this process solves and sums over: [first, second).
  std::pair<std::size_t, std::size_t> owned() const {
    return part.distributed() ? std::pair{part.owned_begin, part.owned_end} : std::pair{std::size_t{0}, size()};
  }
  /// The number of points of the whole system (all ranks').
  std::int64_t global_size() const { return part.distributed() ? part.global_count : static_cast<std::int64_t>(size()); }
  /// The boundary condition of region r.
  const BoundaryCondition& condition(int r) const;
};

/// The grid build_system puts its points on: cell centres aligned with bounds.min (nodes at
/// bounds.min + (i + ½)h), covering `bounds` grown by `margin` plus one cell, unused axes of extent 1.
/// @throw ParameterError when the grid would be too large (per axis or in total) for h.
UniformGrid covering_grid(const BoundingBox& bounds, int dimension, double h, double margin);

/// Builds the discrete problem. The grid has nodes at cell centres aligned with bounds.min and
/// covers the points the formulation needs (Ω, Ω's value collars, or {φ_ε > 0}, or Ω + ε).
/// It runs the six stages of SystemBuilder in order (nonlocal/system_builder.hpp).
/// @param domain the signed distance (s < 0 inside Ω, exact at least band_reach(spec).depth from Γ), the dimension
///        and the box containing Ω; its field must outlive the call (the System keeps no pointer to it).
/// @param spec grid spacing h, horizon δ, kernel, formulation, layer, κ, source and boundary data per region.
/// @param progress reports the long loops ("sampling the geometry", "tangential correction",
///        "boundary layer") with their fractions, from worker threads; an exception thrown from it
///        cancels the build and propagates (geometry/progress.hpp).
/// @param ranks an MPI run's collective (3D only): each rank builds the points of its slab of z-planes and the halo
///        its rows read (System::part; docs/design.md section 10), and every rank must call build_system. Null:
///        one process builds everything.
/// @param z_cuts with `ranks`: ranks + 1 world z-values where the slabs begin (estimate_z_cuts), when the caller cut
///        something before the points exist (a mesh's distance band); empty: estimated here.
/// @return the points, operator, layer and data, ready for solve_steady or solve_transient.
/// @throw ParameterError for h ≤ 0, δ ≤ h, ε or δ not smaller than the part's inradius, h larger
///        than the part, non-positive κ, a formulation/boundary combination that is not supported,
///        missing data functions, or a domain without a field.
System build_system(const Domain& domain, const ProblemSpec& spec, const ProgressFn& progress = {},
                    std::shared_ptr<const Collective> ranks = nullptr, std::vector<double> z_cuts = {});

/// How far from Γ a problem reads the signed distance exactly, and what sets it: the band a
/// distance backend must cover (callers add their own margin of grid cells).
struct BandReach {
  double depth = 0.0;  ///< Depth from Γ, world units, to which s must be exact.
  std::string reason;  ///< What sets it, in words (e.g. "horizon delta"), for messages.
};

/// The band build_system reads for `spec` (formulation, layer, layer_kernel, epsilon, sigma,
/// horizon, phase, tangential_correction, mu): the horizon δ; the consistent layer δ, or 2δ with
/// the tangential correction (a truncated row with its coefficient scaled reads s exactly at
/// neighbours up to 2δ deep); a kernel layer its support εσ; DDM ε (clamp) or 3ε (tanh, both
/// sides); SPH ε; vc-nonlocal adds its averaging support μ to the layer's depth.
BandReach band_reach(const ProblemSpec& spec);

/// The domain of an analytic shape, with its exact principal curvatures (the shape must outlive it).
Domain analytic_domain(const AnalyticShape& shape);

}  // namespace nlgeo
