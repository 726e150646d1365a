// build_system's stages (nonlocal/system_builder.hpp): which points, the operator, where each
// point lies, the tangential correction, the boundary layer per formulation and the nonlocal
// average, each over the state the builder keeps between them.
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <string>
#include <utility>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/detail/owned_sums.hpp>
#include <nlgeo/nonlocal/detail/parallel.hpp>
#include <nlgeo/nonlocal/distributed.hpp>
#include <nlgeo/nonlocal/system_builder.hpp>

namespace nlgeo {

namespace {

double jacobian_from_curvatures(const std::array<double, 2>& k, int dimension, double s) {
  double j = 1.0;
  for (int c = 0; c < std::min(dimension - 1, 2); ++c) j *= 1.0 + s * k[static_cast<std::size_t>(c)];
  return j;
}

// CDF of a sum of independent uniforms on [−a_k, a_k] (the distribution of n·ξ for ξ uniform in a
// cell, a_k = h |n_k| / 2), evaluated at t. Axes with a_k ≈ 0 are dropped.
double uniform_sum_cdf(std::array<double, 3> a, int dimension, double t, double h) {
  std::array<double, 3> kept{};
  int m = 0;
  for (int k = 0; k < dimension; ++k)
    if (a[static_cast<std::size_t>(k)] > 1e-4 * h) kept[static_cast<std::size_t>(m++)] = a[static_cast<std::size_t>(k)];
  if (m == 0) return t >= 0.0 ? 1.0 : 0.0;
  double total = 0.0, span = 0.0, denominator = 1.0, factorial = 1.0;
  for (int k = 0; k < m; ++k) {
    span += kept[static_cast<std::size_t>(k)];
    denominator *= 2.0 * kept[static_cast<std::size_t>(k)];
    factorial *= (k + 1);
  }
  if (t <= -span) return 0.0;
  if (t >= span) return 1.0;
  for (int mask = 0; mask < (1 << m); ++mask) {
    double shift = t, sign = 1.0;
    for (int k = 0; k < m; ++k) {
      const bool plus = (mask >> k) & 1;
      shift += plus ? kept[static_cast<std::size_t>(k)] : -kept[static_cast<std::size_t>(k)];
      sign *= plus ? 1.0 : -1.0;
    }
    if (shift > 0.0) total += sign * std::pow(shift, m);
  }
  return std::clamp(total / (denominator * factorial), 0.0, 1.0);
}

void check_spec(const Domain& domain, const ProblemSpec& spec) {
  if (domain.field == nullptr) throw ParameterError("the domain has no distance field");
  const int d = domain.dimension;
  if (d < 1 || d > 3) throw ParameterError("dimension must be 1, 2 or 3, got " + std::to_string(d));
  const double h = spec.spacing, delta = spec.horizon;
  if (!(h > 0.0) || !std::isfinite(h)) throw ParameterError("grid spacing h must be positive, got " + format_number(h));
  if (!(delta > h * (1.0 + 1e-12)) || !std::isfinite(delta))
    throw ParameterError("horizon delta = " + format_number(delta) + " is not larger than the grid spacing h = " + format_number(h) +
                         ": every kernel vanishes at the horizon, so no point has a neighbour; use delta > h (typically 3h)");
  if (spec.boundary.empty()) throw ParameterError("no boundary condition given; give at least one (a zero flux for insulated walls)");
  for (const BoundaryCondition& bc : spec.boundary) {
    switch (bc.kind) {
      case BoundaryKind::flux:
        if (!bc.flux) throw ParameterError("a flux boundary condition has no flux function g");
        break;
      case BoundaryKind::robin:
        if (!(bc.alpha > 0.0) || !std::isfinite(bc.alpha))
          throw ParameterError("Robin coefficient alpha must be positive, got " + format_number(bc.alpha) +
                               " (use a flux condition for alpha = 0)");
        if (!bc.ambient) throw ParameterError("a Robin boundary condition has no ambient value u_inf");
        break;
      case BoundaryKind::value:
        if (!bc.value) throw ParameterError("a value boundary condition has no value function");
        if (spec.formulation == Formulation::ddm || spec.formulation == Formulation::sph)
          throw ParameterError("fixed values are volume constraints on a collar outside Γ, which the " + to_string(spec.formulation) +
                               " formulation's extended domain covers; use vc-local, vc-nonlocal or csr-sph");
        break;
      case BoundaryKind::nonlinear:
        if (!bc.nonlinear || !bc.nonlinear_derivative) throw ParameterError("a nonlinear boundary condition needs g(u) and dg/du");
        break;
    }
  }
}

}  // namespace

SystemBuilder::SystemBuilder(const Domain& the_domain, const ProblemSpec& the_spec, ProgressFn the_progress,
                             std::shared_ptr<const Collective> the_ranks, std::vector<double> the_z_cuts)
    : domain(the_domain),
      spec(the_spec),
      progress(std::move(the_progress)),
      ranks(std::move(the_ranks)),
      z_cuts(std::move(the_z_cuts)),
      d(the_domain.dimension),
      h(the_spec.spacing),
      delta(the_spec.horizon) {
  check_spec(domain, spec);
  if (ranks && !z_cuts.empty() && z_cuts.size() != static_cast<std::size_t>(ranks->size()) + 1)
    throw ParameterError("distributed build: " + std::to_string(z_cuts.size()) + " slab cuts for " + std::to_string(ranks->size()) +
                         " ranks; give ranks + 1");
  if (ranks && d != 3)
    throw ParameterError("a distributed build splits the grid into slabs of z-planes: it needs a 3D domain, not " + std::to_string(d) +
                         "D");
}

void SystemBuilder::advance(Step step, const char* name) {
  if (step != next_)
    throw ParameterError(std::string("SystemBuilder: ") + name +
                         " was called out of order; call select_points, build_operator, "
                         "locate_points, correct_tangential_moments, build_layer and average_nonlocally once each, in that order");
  next_ = static_cast<Step>(static_cast<int>(step) + 1);
}

void SystemBuilder::select_points() {
  advance(Step::select_points, "select_points");
  start();
  sample_points();
  stage("sample geometry");
  check_sizes();
}

void SystemBuilder::build_operator() {
  advance(Step::build_operator, "build_operator");
  make_stencil();
  find_cut_pairs();
  make_operator();
  stage("operator");
}

void SystemBuilder::correct_tangential_moments() {
  advance(Step::correct_tangential_moments, "correct_tangential_moments");
  scale_tangential_moments();
}

void SystemBuilder::build_layer() {
  advance(Step::build_layer, "build_layer");
  layer_per_formulation();
  outside_nodes = {};
  outside_s = {};
  finish_layer();
  stage("boundary layer");
}

System SystemBuilder::take() {
  if (next_ != Step::done) throw ParameterError("SystemBuilder: take() before every stage ran; call average_nonlocally first");
  next_ = Step::taken;
  return std::move(sys);
}

void SystemBuilder::stage(const char* name) {
  const auto now = std::chrono::steady_clock::now();
  sys.stage_seconds.emplace_back(name, std::chrono::duration<double>(now - clock).count());
  clock = now;
}

void SystemBuilder::start() {
  sys.spec = spec;
  sys.dimension = d;
  sys.epsilon = spec.epsilon > 0.0 ? spec.epsilon : delta;
  eps = sys.epsilon;
  if (!std::isfinite(eps)) throw ParameterError("epsilon must be finite");
  sys.kernel = make_kernel(spec.kernel, d, spec.kernel_options);
  const bool needs_sph = spec.formulation == Formulation::csr_sph || spec.formulation == Formulation::sph;
  if (needs_sph && !sys.kernel.has_sph())
    throw ParameterError("the " + to_string(spec.formulation) + " formulation needs an SPH kernel W (gaussian, quintic or linear), not '" +
                         spec.kernel + "'");
}

// Which points: Ω, plus value collars, or the formulation's extended domain; s, n, p and cut
// volumes at each.
void SystemBuilder::sample_points() {
  bool has_value = false;
  for (const BoundaryCondition& bc : spec.boundary) has_value = has_value || bc.kind == BoundaryKind::value;
  double keep_below = 0.0;  // points with s < keep_below (value collars handled per region)
  if (spec.formulation == Formulation::sph) keep_below = eps;
  if (spec.formulation == Formulation::ddm && spec.phase == PhaseField::tanh) keep_below = 3.0 * eps;
  const double collar = has_value ? delta : 0.0;
  const double margin = std::max(keep_below, collar) + h;
  sys.points.nodes.grid = covering_grid(domain.bounds, d, h, margin);
  const UniformGrid& grid = sys.points.nodes.grid;

  clock = std::chrono::steady_clock::now();
  // Cut cells: the fraction of node a's cell inside Ω with Γ planar across the cell.
  const bool cut = spec.cut_cells && (spec.formulation == Formulation::vc_local || spec.formulation == Formulation::vc_nonlocal);
  constexpr double kMinFraction = 1e-6;  // smaller slivers are dropped (their volume is below round-off of a sum)
  auto cut_fraction = [&](const SurfacePoint& q) {
    const std::array<double, 3> half{0.5 * h * std::abs(q.normal[0]), 0.5 * h * std::abs(q.normal[1]), 0.5 * h * std::abs(q.normal[2])};
    return uniform_sum_cdf(half, d, -q.s, h);
  };
  auto kept = [&](const SurfacePoint& q) {
    if (q.s < keep_below) return true;
    const BoundaryCondition& bc = spec.boundary[std::min(static_cast<std::size_t>(std::max(q.region, 0)), spec.boundary.size() - 1)];
    if (cut && q.s < 0.5 * h * (std::abs(q.normal[0]) + std::abs(q.normal[1]) + std::abs(q.normal[2])) && bc.kind != BoundaryKind::value &&
        cut_fraction(q) > kMinFraction)
      return true;
    return q.s < collar && bc.kind == BoundaryKind::value;
  };
  // The consistent layer reads s at the nodes just outside the points (within δ of one): those
  // are kept too, sparse, so nothing is stored per node of the box.
  const double outside_reach = std::max({keep_below, collar, 0.5 * h * d}) + delta + 2.0 * h;
  const std::pair<int, int> window = ranks ? plan_slab(kept) : std::pair{0, grid.dims[2]};
  std::vector<SampledLines> blocks = sample_lines(kept, outside_reach, window);
  join_samples(blocks);
  number_points(window);
  const std::size_t n = sys.points.nodes.size();
  detail::for_each(n, [&](std::size_t a) {
    const int region = sys.region[a];
    const double s_a = sys.s[a];
    if (cut && sys.condition(region).kind != BoundaryKind::value) {
      const double fraction = cut_fraction({.s = s_a, .normal = sys.normal[a]});
      if (fraction < 1.0) sys.points.volume[a] = grid.cell_volume() * fraction;
      sys.inside[a] = fraction > kMinFraction ? 1 : 0;
    }
    if (s_a >= 0.0 && sys.condition(region).kind == BoundaryKind::value && spec.formulation != Formulation::sph &&
        spec.formulation != Formulation::ddm)
      sys.fixed[a] = 1;
  });
  sys.max_depth = std::max(0.0, detail::max_of(n, [&](std::size_t a) { return -sys.s[a]; }));
  if (ranks) ranks->max(std::span<double>(&sys.max_depth, 1));
  const auto [first, last] = sys.owned();
  sys.fixed_count = static_cast<std::size_t>(owned_total(static_cast<double>(
      std::count(sys.fixed.begin() + static_cast<std::ptrdiff_t>(first), sys.fixed.begin() + static_cast<std::ptrdiff_t>(last), 1))));
}

// The slabs balance the points per z-plane, estimated before any point exists (estimate_z_cuts:
// a lattice of at most 64 x 64 nodes per plane, no communication). The rank then samples its
// slab and the halo planes its rows read: the horizon, and the averaging support μ of vc-nonlocal.
std::pair<int, int> SystemBuilder::plan_slab(const std::function<bool(const SurfacePoint&)>& kept) {
  const UniformGrid& grid = sys.points.nodes.grid;
  const int planes = grid.dims[2], size = ranks->size(), rank = ranks->rank();
  sys.part.ranks = ranks;
  // The caller's cuts, or this grid's own estimate from the kept points (the same on every rank).
  const std::vector<double> cuts = !z_cuts.empty() ? z_cuts
                                                   : estimate_z_cuts(
                                                         grid, [&](const Vec3& x) { return kept(domain.field->query(x)); }, size);
  for (const double z : cuts)  // the planes at or above each cut
    sys.part.plane_cuts.push_back(static_cast<int>(std::clamp(std::ceil((z - grid.origin[2]) / grid.spacing), 0.0, double(planes))));
  const double mu = spec.formulation == Formulation::vc_nonlocal ? (spec.mu > 0.0 ? spec.mu : delta) : 0.0;
  sys.part.halo = std::max(1, static_cast<int>(std::floor(std::max(delta, mu) / h + 1e-9)));
  const auto r = static_cast<std::size_t>(rank);
  return {std::max(0, sys.part.plane_cuts[r] - sys.part.halo), std::min(planes, sys.part.plane_cuts[r + 1] + sys.part.halo)};
}

// Points are sorted by node, z slowest: a rank's window of whole planes is one range of the
// global point order, and its slab one range of the window.
void SystemBuilder::number_points(std::pair<int, int> window) {
  const std::vector<std::int64_t>& nodes = sys.points.nodes.nodes;
  if (!ranks) {
    if (nodes.empty())
      throw ParameterError("no grid node (spacing h = " + format_number(h) +
                           ") lies inside the domain: h is larger than the part; use a smaller h");
    return;
  }
  const UniformGrid& grid = sys.points.nodes.grid;
  const std::int64_t plane = static_cast<std::int64_t>(grid.dims[0]) * grid.dims[1];
  const auto r = static_cast<std::size_t>(ranks->rank());
  const int k0 = sys.part.plane_cuts[r], k1 = sys.part.plane_cuts[r + 1];
  auto first_in = [&](int k) { return static_cast<std::size_t>(std::lower_bound(nodes.begin(), nodes.end(), k * plane) - nodes.begin()); };
  std::vector<double> per_plane(static_cast<std::size_t>(grid.dims[2]), 0.0);
  for (int k = k0; k < k1; ++k) per_plane[static_cast<std::size_t>(k)] = static_cast<double>(first_in(k + 1) - first_in(k));
  ranks->sum(per_plane);
  double before = 0.0, total = 0.0;
  for (int k = 0; k < grid.dims[2]; ++k) {
    if (k < window.first) before += per_plane[static_cast<std::size_t>(k)];
    total += per_plane[static_cast<std::size_t>(k)];
  }
  if (total == 0.0)
    throw ParameterError("no grid node (spacing h = " + format_number(h) +
                         ") lies inside the domain: h is larger than the part; use a smaller h");
  for (std::size_t q = 0; q + 1 < sys.part.plane_cuts.size(); ++q) {  // the same test on every rank
    double slab = 0.0;
    for (int k = sys.part.plane_cuts[q]; k < sys.part.plane_cuts[q + 1]; ++k) slab += per_plane[static_cast<std::size_t>(k)];
    if (slab == 0.0)
      throw ParameterError("the slab of rank " + std::to_string(q) + " holds no point of the domain (" +
                           std::to_string(sys.part.plane_cuts.size() - 1) + " ranks for " + std::to_string(static_cast<long long>(total)) +
                           " points); run on fewer ranks");
  }
  sys.part.owned_begin = first_in(k0);
  sys.part.owned_end = first_in(k1);
  sys.part.global_first = static_cast<std::int64_t>(before);
  sys.part.global_count = static_cast<std::int64_t>(total);
}

double SystemBuilder::owned_total(double value) const {
  if (ranks) ranks->sum(std::span<double>(&value, 1));
  return value;
}

bool SystemBuilder::any_rank(bool value) const {
  double v = value ? 1.0 : 0.0;
  if (ranks) ranks->max(std::span<double>(&v, 1));
  return v > 0.0;
}

// Every node of the box queried once, in blocks of grid lines in parallel: each block keeps its
// points' samples and the s of its nodes within `outside_reach` of Ω that are not points.
std::vector<SystemBuilder::SampledLines> SystemBuilder::sample_lines(const std::function<bool(const SurfacePoint&)>& kept,
                                                                     double outside_reach, std::pair<int, int> planes) const {
  const UniformGrid& grid = sys.points.nodes.grid;
  const std::int64_t plane = static_cast<std::int64_t>(grid.dims[0]) * grid.dims[1];
  const std::int64_t first = planes.first * plane, last = planes.second * plane, nodes = last - first;
  const std::int64_t per_block = 64 * static_cast<std::int64_t>(grid.dims[0]);
  std::vector<SampledLines> blocks(static_cast<std::size_t>((nodes + per_block - 1) / per_block));
  std::atomic<std::int64_t> sampled{0};
  tbb::parallel_for(std::size_t{0}, blocks.size(), [&](std::size_t b) {
    const std::int64_t begin = first + static_cast<std::int64_t>(b) * per_block, end = std::min(last, begin + per_block);
    SampledLines& out = blocks[b];
    for (std::int64_t i = begin; i < end; ++i) {
      const SurfacePoint q = domain.field->query(grid.position(grid.coord(i)));
      if (kept(q)) {
        out.nodes.push_back(i);
        out.samples.push_back(q);
      } else if (q.s < outside_reach) {
        out.outside_nodes.push_back(i);
        out.outside_s.push_back(q.s);
      }
    }
    if (progress)
      report_progress(progress, "sampling the geometry",
                      static_cast<double>(sampled.fetch_add(end - begin) + (end - begin)) / static_cast<double>(nodes));
  });
  return blocks;
}

// The blocks' samples in block (= node) order into the points' arrays, each block released once
// copied.
void SystemBuilder::join_samples(std::vector<SampledLines>& blocks) {
  std::size_t n = 0, outside = 0;
  std::vector<std::size_t> first(blocks.size()), outside_first(blocks.size());
  for (std::size_t b = 0; b < blocks.size(); ++b) {
    first[b] = n;
    outside_first[b] = outside;
    n += blocks[b].nodes.size();
    outside += blocks[b].outside_nodes.size();
  }
  sys.points.nodes.nodes.resize(n);
  sys.points.volume.assign(n, sys.points.nodes.grid.cell_volume());
  sys.s.resize(n);
  sys.normal.resize(n);
  sys.closest.resize(n);
  sys.region.resize(n);
  sys.fixed.assign(n, 0);
  sys.inside.resize(n);
  outside_nodes.resize(outside);
  outside_s.resize(outside);
  tbb::parallel_for(std::size_t{0}, blocks.size(), [&](std::size_t b) {
    SampledLines& block = blocks[b];
    for (std::size_t k = 0; k < block.nodes.size(); ++k) {
      const std::size_t a = first[b] + k;
      const SurfacePoint& q = block.samples[k];
      sys.points.nodes.nodes[a] = block.nodes[k];
      sys.s[a] = q.s;
      sys.normal[a] = q.normal;
      sys.closest[a] = q.closest;
      sys.region[a] = q.region;
      sys.inside[a] = q.s < 0.0 ? 1 : 0;
    }
    std::copy(block.outside_nodes.begin(), block.outside_nodes.end(),
              outside_nodes.begin() + static_cast<std::ptrdiff_t>(outside_first[b]));
    std::copy(block.outside_s.begin(), block.outside_s.end(), outside_s.begin() + static_cast<std::ptrdiff_t>(outside_first[b]));
    block = SampledLines{};
  });
}

double SystemBuilder::outside_distance(const Coord& c, const Vec3& x, std::size_t near) const {
  const UniformGrid& grid = sys.points.nodes.grid;
  if (grid.contains(c))
    if (const std::int64_t e = find_sorted_near(outside_nodes, grid.linear_index(c), near); e >= 0)
      return outside_s[static_cast<std::size_t>(e)];
  return domain.field->query(x).s;  // beyond the sampled reach: rare, exact
}

void SystemBuilder::check_sizes() {
  // Sizes against the part.
  if (!(sys.max_depth > 0.0))
    throw ParameterError("no grid node (spacing h = " + format_number(h) +
                         ") lies inside the domain: h is larger than the part; use a smaller h");
  if (!(delta < sys.max_depth))
    throw ParameterError("horizon delta = " + format_number(delta) + " is not smaller than the part's inradius on this grid (" +
                         format_number(sys.max_depth) +
                         "): the nonlocal interaction would span the whole part; use a smaller delta (and h)");
  const double layer_width = spec.layer == LayerChoice::kernel ? eps * spec.sigma : eps;
  if (!(layer_width < sys.max_depth))
    throw ParameterError("the boundary layer width epsilon*sigma = " + format_number(layer_width) +
                         " is not smaller than the part's inradius on this grid (" + format_number(sys.max_depth) +
                         "); use a smaller epsilon");
}

void SystemBuilder::make_operator() {
  const std::size_t n = sys.size();
  // κ and ψ coefficient.
  sys.kappa.assign(n, 1.0);
  if (spec.kappa) {
    for (std::size_t a = 0; a < n; ++a) {
      const double k = spec.kappa(sys.points.nodes.position(a));
      if (!(k > 0.0) || !std::isfinite(k))
        throw ParameterError("the diffusion coefficient kappa must be positive, got " + format_number(k) + " at (" +
                             format_number(sys.points.nodes.position(a)[0]) + ", " + format_number(sys.points.nodes.position(a)[1]) + ", " +
                             format_number(sys.points.nodes.position(a)[2]) + ")");
      sys.kappa[a] = k;
    }
  }
  std::vector<double> psi_coefficient = sys.kappa;
  if (spec.formulation == Formulation::ddm) {
    phase.resize(n);
    for (std::size_t a = 0; a < n; ++a) {
      phase[a] = phase_field(spec.phase, eps, sys.s[a]);
      psi_coefficient[a] *= phase[a];
    }
  }
  const bool uniform = !spec.kappa && spec.formulation != Formulation::ddm;
  if (!scales_rows())  // else built once, with the scaled coefficient, by the tangential correction
    sys.op = std::make_unique<StencilOperator>(
        sys.points, sys.stencil,
        StencilOperatorOptions{
            .kappa = uniform ? std::vector<double>{} : psi_coefficient, .allow_zero_kappa = false, .cut = sys.cut_pairs});
}

void SystemBuilder::make_stencil() {
  StencilOptions so;
  so.dimension = d;
  so.spacing = h;
  so.horizon = delta;
  so.moment_correction = spec.moment_correction;
  const Kernel kernel = sys.kernel;
  sys.stencil = build_stencil(so, [&](double r) { return kernel.value(r); });
  if (ranks && halo_planes(sys.stencil) > sys.part.halo)
    throw Error("distributed build: the stencil reaches " + std::to_string(halo_planes(sys.stencil)) + " planes, the halo holds " +
                std::to_string(sys.part.halo));
}

// Line of sight (docs/design.md section 6): a pair within δ is cut when the segment between its
// points leaves Ω. Only pairs with both ends within δ of Γ can be (a deeper end's ball of radius
// |s| holds the whole segment), and of those only the ones the two balls about their ends do not
// cover are traced: from the first ball's rim, steps of the distance to Γ (s is 1-Lipschitz, so
// no step passes a point of s > 0) of at least h/16 until the second ball or a point outside.
void SystemBuilder::find_cut_pairs() {
  sys.cut_pairs.clear();
  if (!spec.line_of_sight || (spec.formulation != Formulation::vc_local && spec.formulation != Formulation::vc_nonlocal)) return;
  // In a convex Ω every segment between two points (the ends below stay in Ω or on Γ) stays in Ω:
  // nothing to cut.
  if (domain.convex) return;
  const std::size_t n = sys.size();
  const std::vector<StencilOffset>& offsets = sys.stencil.offsets;
  std::vector<std::int32_t> mirror(offsets.size(), -1);  // the offset −o of each o
  for (std::size_t o = 0; o < offsets.size(); ++o)
    for (std::size_t p = 0; p < offsets.size(); ++p)
      if (offsets[p].offset[0] == -offsets[o].offset[0] && offsets[p].offset[1] == -offsets[o].offset[1] &&
          offsets[p].offset[2] == -offsets[o].offset[2])
        mirror[o] = static_cast<std::int32_t>(p);
  const double reach = delta * (1.0 + 1e-12);
  const auto shallow = [&](std::size_t a) { return !sys.fixed[a] && sys.s[a] > -reach; };
  // A point's segments start where its material is: for a cut cell (whose node may even lie
  // outside Γ, in a gap narrower than h) and the shallow points, a quarter cell behind the foot of
  // its normal. From Γ itself every chord along a direction in which Γ is concave would leave Ω;
  // from h/4 deep only those of features concave on a radius below about 4.5 h (δ = 3h) do. In a
  // wall thinner than that the end stays on this side of its middle (s there at least half as
  // deep as the step), or on Γ.
  const double skin = 0.25 * h;
  std::vector<Vec3> end(n);
  std::vector<double> end_s(n);
  detail::for_each(n, [&](std::size_t a) {
    end[a] = sys.points.nodes.position(a);
    end_s[a] = sys.s[a];
    if (!shallow(a) || sys.s[a] <= -skin) return;
    for (double depth = skin; depth > 1e-3 * h; depth *= 0.5) {
      const Vec3 x = sys.closest[a] - depth * sys.normal[a];
      if (domain.field->query(x).s <= -0.5 * depth) {
        end[a] = x;
        end_s[a] = -0.5 * depth;
        return;
      }
    }
    end[a] = sys.closest[a];
    end_s[a] = 0.0;
  });
  constexpr std::size_t kChunk = 1024;  // fixed chunks: the pairs do not depend on the thread count
  const std::size_t chunks = (n + kChunk - 1) / kChunk;
  std::vector<std::vector<CutPair>> found(chunks);
  std::vector<std::int64_t> tests(chunks, 0), exact(chunks, 0);
  tbb::parallel_for(std::size_t{0}, chunks, [&](std::size_t chunk) {
    for (std::size_t a = chunk * kChunk; a < std::min(n, (chunk + 1) * kChunk); ++a) {
      if (!shallow(a)) continue;
      const Coord c = sys.points.nodes.coord(a);
      const auto near_outside = static_cast<std::size_t>(
          std::lower_bound(outside_nodes.begin(), outside_nodes.end(), sys.points.nodes.nodes[a]) - outside_nodes.begin());
      for (std::size_t o = 0; o < offsets.size(); ++o) {
        const auto& step = offsets[o].offset;
        if (step[2] < 0 || (step[2] == 0 && (step[1] < 0 || (step[1] == 0 && step[0] <= 0)))) continue;  // each pair once
        const std::int64_t j = sys.points.nodes.find_near({c[0] + step[0], c[1] + step[1], c[2] + step[2]}, a);
        if (j < 0 || !shallow(static_cast<std::size_t>(j))) continue;
        const auto b = static_cast<std::size_t>(j);
        const int traced = leaves_domain(end[a], end_s[a], end[b], end_s[b], a, near_outside, exact[chunk]);
        tests[chunk] += traced != 0 ? 1 : 0;
        if (traced < 0) {
          found[chunk].push_back({static_cast<std::int32_t>(a), static_cast<std::int32_t>(b), static_cast<std::int32_t>(o)});
          found[chunk].push_back({static_cast<std::int32_t>(b), static_cast<std::int32_t>(a), mirror[o]});
        }
      }
    }
  });
  for (std::size_t chunk = 0; chunk < chunks; ++chunk) {
    sys.cut_pairs.insert(sys.cut_pairs.end(), found[chunk].begin(), found[chunk].end());
    sys.sight_tests += tests[chunk];
    sys.sight_queries += exact[chunk];
  }
  std::sort(sys.cut_pairs.begin(), sys.cut_pairs.end());
  stage("line of sight");
}

// s above this (in units of h) is outside: a point on Γ reads s of the order of the single
// precision mesh files are read in (6e-9 on a box of extent 1.6), and a chord along a face must
// not count as leaving it. Gaps narrower than h/1000 count as closed.
constexpr double kOutsideTolerance = 1e-3;

// Between two points inside Ω (sa, sb < 0): 0 when the balls of radius |s| about them cover the
// segment; 1 traced, inside Ω; −1 traced, it leaves Ω (s > 0 somewhere along it). Each node
// certifies a ball of radius |s| on its side of Γ (s is 1-Lipschitz): the trace runs from ball to
// ball of the nodes about it while they cover it, leaves Ω when it enters an outside node's
// ball, and elsewhere asks the field itself (`queries` counts those), stepping by the distance
// to Γ there, at least h/16. No tangent plane stands in for Γ: at an L's inner corner the plane
// of one arm runs through the other, and steps read from it jumped over the corner's outside.
int SystemBuilder::leaves_domain(const Vec3& xa, double sa, const Vec3& xb, double sb, std::size_t near, std::size_t near_outside,
                                 std::int64_t& queries) const {
  const Vec3 chord = xb - xa;
  const double length = norm(chord);
  double t = -sa;
  const double end = length + sb;
  if (t >= end) return 0;
  const Vec3 direction = (1.0 / length) * chord;
  const UniformGrid& grid = sys.points.nodes.grid;
  const double min_step = h / 16.0, outside = kOutsideTolerance * h;
  // The nodes' s along a grid row, x = c.x … c.x + side − 1 (0 where a node is not sampled, or
  // off the grid: it certifies nothing): one search per row among the points, then among the
  // outside nodes, and the rest by walking on (a row's nodes are consecutive keys).
  double row[4];
  const auto fill_row = [&](const Coord& c, int side) {
    std::fill(row, row + side, 0.0);
    if ((d > 1 && (c[1] < 0 || c[1] >= grid.dims[1])) || (d > 2 && (c[2] < 0 || c[2] >= grid.dims[2]))) return;
    const int first = std::max(0, -c[0]), last = std::min(side, grid.dims[0] - c[0]);  // [first, last) on the grid
    if (first >= last) return;
    const std::int64_t key = grid.linear_index({c[0] + first, c[1], c[2]});
    bool found[4] = {false, false, false, false};
    const auto scan = [&](const std::vector<std::int64_t>& keys, const std::vector<double>& values, std::size_t hint) {
      for (std::size_t j = lower_bound_near(keys, key, hint); j < keys.size() && keys[j] < key + (last - first); ++j) {
        const auto i = static_cast<std::size_t>(first + (keys[j] - key));
        if (!found[i]) row[i] = values[j], found[i] = true;
      }
    };
    scan(sys.points.nodes.nodes, sys.s, near);
    scan(outside_nodes, outside_s, near_outside);
  };
  // The farthest t the balls of the nodes about p carry the segment to from t (t itself when none
  // holds p), or −1 when p is in an outside node's ball: the corners of p's cell (ring 0) or the
  // nodes of the 4^d cells about it (ring 1).
  const auto carried = [&](const Vec3& p, int ring) {
    Coord base{};
    for (std::size_t k = 0; k < static_cast<std::size_t>(d); ++k)
      base[k] = static_cast<int>(std::floor((p[k] - grid.origin[k]) / h)) - ring;
    const int side = 2 + 2 * ring, rows = d == 3 ? side * side : d == 2 ? side : 1;
    double reach = t;
    for (int r = 0; r < rows; ++r) {
      Coord c = base;
      if (d > 1) c[1] += r % side;
      if (d > 2) c[2] += r / side;
      fill_row(c, side);
      for (int i = 0; i < side; ++i, ++c[0]) {
        const double s = row[i];
        const Vec3 x = grid.position(c);
        const double gap = norm(p - x);
        if (s > outside && gap < s - outside) return -1.0;
        if (s < 0.0 && gap < -s) {
          const double u = dot(x - xa, direction), across = std::max(0.0, dot(x - xa, x - xa) - u * u);
          reach = std::max(reach, u + std::sqrt(std::max(0.0, s * s - across)));
        }
      }
    }
    return reach;
  };
  for (int k = 0; k < 4096 && t < end; ++k) {
    const Vec3 p = xa + t * direction;
    double reach = carried(p, 0);
    if (reach >= 0.0 && reach < t + min_step) reach = std::max(reach, carried(p, 1));
    if (reach < 0.0) return -1;
    if (reach >= t + min_step) {
      t = reach;
      continue;
    }
    ++queries;
    const double q = domain.field->query(p).s;
    if (q > outside) return -1;
    t += std::max(-q, min_step);
  }
  return 1;
}

// The cut pairs whose both ends are in the shell, in its numbering (shell is ascending).
std::vector<CutPair> SystemBuilder::shell_cuts(const std::vector<std::size_t>& shell) const {
  std::vector<CutPair> out;
  if (sys.cut_pairs.empty()) return out;
  auto at = [&](std::int32_t i) {
    const auto it = std::lower_bound(shell.begin(), shell.end(), static_cast<std::size_t>(i));
    return it != shell.end() && *it == static_cast<std::size_t>(i) ? static_cast<std::int32_t>(it - shell.begin()) : -1;
  };
  for (const CutPair& c : sys.cut_pairs) {
    const std::int32_t row = at(c.row), column = at(c.column);
    if (row >= 0 && column >= 0) out.push_back({row, column, c.offset});
  }
  return out;
}

bool SystemBuilder::scales_rows() const {
  return (spec.formulation == Formulation::vc_local || spec.formulation == Formulation::vc_nonlocal) &&
         spec.layer == LayerChoice::consistent && spec.tangential_correction && d >= 2;
}

void SystemBuilder::locate_points() {
  advance(Step::locate_points, "locate_points");
  // Faces of a piecewise-smooth Γ near each row (nonlocal/consistent_layer): the tangential correction
  // acts along every face a row sees, and the layer is split by face.
  split_by_face = spec.face_split && spec.formulation == Formulation::vc_local && spec.layer == LayerChoice::consistent && d == 3 &&
                  domain.field->face_count() > 0;
  face_reach = (spec.tangential_correction ? 2.0 : 1.0) * delta * (1.0 + 1e-12);
  faces = split_by_face ? near_faces(*domain.field, sys.points.nodes, sys.s, face_reach) : NearFaces{};
  sys.location = point_locations(sys, faces, delta * (1.0 + 1e-12));
}

// Tangential moment correction (consistent layer, d ≥ 2): rows the volume constraint truncates
// see only part of the ball, so their tangential second moment m_T < 1 and the layer diffuses
// less along Γ than the interior: an O(δ) error of the effective boundary condition (∂ₙu = g −
// O(δ) Δ_Γ u). Scaling the row's coefficient, ψ_ij = c_i κ_i + c_j κ_j with c_i ≈ 1 / m_T,i,
// restores it and keeps the operator symmetric. m_T,i comes from the operator's own neighbours:
// M2_i = Σ_j W_ij (x_j − x_i)_a (x_j − x_i)_b.
void SystemBuilder::scale_tangential_moments() {
  const std::size_t n = sys.size();
  sys.layer_scale.assign(n, 1.0);
  if (!scales_rows()) return;
  // Only rows within δ of Γ are scaled, and their sums read neighbours within 2δ: the passes run
  // on that shell alone (its own rows deeper than δ are truncated by the shell, never read).
  std::vector<std::size_t> shell;
  for (std::size_t i = 0; i < n; ++i)
    if (-sys.s[i] <= 2.0 * delta * (1.0 + 1e-12)) shell.push_back(i);
  const std::size_t m = shell.size();
  PointSet shell_points;
  shell_points.nodes.grid = sys.points.nodes.grid;
  shell_points.nodes.nodes.resize(m);
  shell_points.volume.resize(m);
  for (std::size_t k = 0; k < m; ++k) {
    shell_points.nodes.nodes[k] = sys.points.nodes.nodes[shell[k]];
    shell_points.volume[k] = sys.points.volume[shell[k]];
  }
  // M2_i(a) = Σ_j (a_i + a_j) W_ij dx dxᵀ (a = c, W_ij = w_o V_j/h^d, dx = x_j − x_i) is linear
  // in a: M2 = a_i S_i + T_i(a), with S_i = T_i(1) and T_i(a) = Σ_j a_j W_ij dx dxᵀ, one sweep of
  // the shell's neighbours per pass (StencilOperator::second_moments).
  const StencilOperator geometric(shell_points, sys.stencil,
                                  StencilOperatorOptions{.kappa = {}, .allow_zero_kappa = false, .cut = shell_cuts(shell)});
  std::vector<std::uint8_t> scaled_row(m);  // the rows the passes scale
  for (std::size_t k = 0; k < m; ++k) scaled_row[k] = !sys.fixed[shell[k]] && -sys.s[shell[k]] <= delta * (1.0 + 1e-12) ? 1 : 0;
  const std::vector<std::array<double, 6>> projector = tangential_projectors(shell, scaled_row);
  std::array<std::vector<double>, 6> geometry_moment, weighted_moment;
  geometric.second_moments(std::vector<double>(m, 1.0), scaled_row, geometry_moment);
  // c_i ← c_i / m_T,i(c) to a fixed point (measured: 12–16 passes to 1e-6; stopping at 3 left
  // the 3D errors 1.5–1.7× higher); at most 4 so the rows that see least of the ball stay sane,
  // and at least 1/4: the rows just inside a scaled one see more than the full tangential moment
  // through their scaled neighbours, and holding them at c = 1 left a first-order flux error
  // (quadratic data on the box: 5.7e-4 at h = 1/96 on the faces' interiors, 2.1e-5 with c < 1;
  // the ball's L2 at h = 1/48 went from 1.50e-4 to 6.2e-5).
  constexpr double kMaxScale = 4.0;
  constexpr int kPasses = 40;
  std::vector<double> coefficient(m);
  for (int pass = 0; pass < kPasses; ++pass) {
    report_progress(progress, "tangential correction", std::min(1.0, static_cast<double>(pass) / 20.0));  // typically 12–40 passes
    for (std::size_t k = 0; k < m; ++k) coefficient[k] = sys.layer_scale[shell[k]];  // geometric: c does not depend on κ
    geometric.second_moments(coefficient, scaled_row, weighted_moment);
    bool changed = false;
    for (std::size_t row = 0; row < m; ++row) {
      const std::size_t i = shell[row];
      if (scaled_row[row] == 0) continue;
      const bool owned = detail::owns(sys, i);  // a halo row's c comes from its own rank
      double m_t = 0.0;                         // Σ_pq P_pq M2_pq, the tangential part of the row's second moment
      for (std::size_t c = 0; c < 6; ++c) m_t += projector[row][c] * (coefficient[row] * geometry_moment[c][row] + weighted_moment[c][row]);
      const double update = std::clamp(1.0 / std::max(m_t, 1e-3), 1.0 / kMaxScale, kMaxScale);
      const double next = std::clamp(sys.layer_scale[i] * update, 1.0 / kMaxScale, kMaxScale);
      changed = changed || (owned && std::abs(next - sys.layer_scale[i]) > 1e-6);
      sys.layer_scale[i] = next;
    }
    if (ranks) ranks->exchange(sys.part, sys.layer_scale);
    sys.tangential_passes = pass + 1;
    if (!any_rank(changed)) break;
  }
  std::vector<double> scaled(n);
  for (std::size_t i = 0; i < n; ++i) scaled[i] = sys.kappa[i] * sys.layer_scale[i];
  sys.op = std::make_unique<StencilOperator>(
      sys.points, sys.stencil, StencilOperatorOptions{.kappa = std::move(scaled), .allow_zero_kappa = false, .cut = sys.cut_pairs});
  stage("tangential correction");
}

// Per scaled shell row, the weights P (xx, xy, xz, yy, yz, zz; off-diagonals doubled) with
// m_T = Σ P_pq M2_pq: interior rows (M2 = 2 I there, ψ = 2) take (I − n nᵀ) / 2(d − 1); rows near
// faces, Σ_k t_k t_kᵀ / 2k over the directions tangent to every face within δ (an edge's
// direction, none at a corner: such rows are not scaled). Fixed over the passes.
std::vector<std::array<double, 6>> SystemBuilder::tangential_projectors(const std::vector<std::size_t>& shell,
                                                                        std::vector<std::uint8_t>& scaled_row) const {
  constexpr int kPairs[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
  std::vector<std::array<double, 6>> out(shell.size(), std::array<double, 6>{});
  detail::for_each(shell.size(), [&](std::size_t row) {
    if (scaled_row[row] == 0) return;
    const std::size_t i = shell[row];
    double p[3][3] = {};
    if (faces.empty() || faces.count(i) == 0) {
      const Vec3& nrm = sys.normal[i];
      for (int a = 0; a < d; ++a)
        for (int b = 0; b < d; ++b)
          p[a][b] = ((a == b ? 1.0 : 0.0) - nrm[static_cast<std::size_t>(a)] * nrm[static_cast<std::size_t>(b)]) / (2.0 * (d - 1));
    } else {
      Vec3 tangent[3];
      const int dims = tangent_basis(faces, i, delta * (1.0 + 1e-12), sys.normal[i], d, tangent);
      if (dims == 0) {
        scaled_row[row] = 0;
        return;
      }
      for (int k = 0; k < dims; ++k)
        for (int a = 0; a < d; ++a)
          for (int b = 0; b < d; ++b)
            p[a][b] += tangent[k][static_cast<std::size_t>(a)] * tangent[k][static_cast<std::size_t>(b)] / (2.0 * dims);
    }
    for (std::size_t c = 0; c < 6; ++c) {
      const int a = kPairs[c][0], b = kPairs[c][1];
      out[row][c] = a == b ? p[a][b] : 2.0 * p[a][b];
    }
  });
  return out;
}

// Boundary layer and source weight, per formulation.
void SystemBuilder::layer_per_formulation() {
  const std::size_t n = sys.size();
  sys.layer.assign(n, 0.0);
  sys.source_weight.assign(n, 1.0);
  sys.reconstruction_depth.assign(n, 0.0);
  switch (spec.formulation) {
    case Formulation::vc_local:
    case Formulation::vc_nonlocal:
      if (spec.layer == LayerChoice::consistent)
        consistent_layer();
      else
        kernel_layer();
      break;
    case Formulation::ddm: {
      BoundaryLayerOptions lo;
      lo.kernel = spec.phase == PhaseField::clamp ? LayerKernel::ddm_clamp : LayerKernel::ddm_tanh;
      lo.epsilon = eps;
      for (std::size_t a = 0; a < n; ++a) {
        sys.layer[a] = boundary_layer(lo, sys.s[a]);
        sys.source_weight[a] = spec.source_weight_phase ? phase[a] : (sys.inside[a] ? 1.0 : 0.0);
      }
      break;
    }
    case Formulation::csr_sph:
      for (std::size_t a = 0; a < n; ++a)
        if (!sys.fixed[a] && sys.s[a] < 0.0) sys.layer[a] = 2.0 * sph_marginal(sys.kernel, -sys.s[a] / eps) / eps;
      break;
    case Formulation::sph:
      for (std::size_t a = 0; a < n; ++a) {
        sys.layer[a] = sph_marginal(sys.kernel, std::abs(sys.s[a]) / eps) / eps;
        sys.source_weight[a] = sys.inside[a] ? 1.0 : 0.0;
      }
      break;
  }
}

void SystemBuilder::consistent_layer() {
  const std::size_t n = sys.size();
  // ζ^b_i: the flux of s row i loses to the volume constraint (its missing neighbours and
  // the missing parts of cut cells) and to the tangential scaling (nonlocal/consistent_layer).
  // For smooth Γ it is Δs − L s; with the tangential correction the rows within δ of a scaled
  // row (depth up to 2δ) differ from the full grid too, by the scaling of their neighbours:
  // they are kept, so that Σ V ζ^b stays the flux of s through Γ (without them it was 0.6% off
  // with the linear kernel).
  bool scaled = false;
  for (double c : sys.layer_scale) scaled = scaled || c != 1.0;
  scaled = any_rank(scaled);
  const double reach = (scaled ? 2.0 : 1.0) * delta * (1.0 + 1e-12);
  std::atomic<std::size_t> layered{0};
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
    if (progress)
      report_progress(progress, "boundary layer",
                      static_cast<double>(layered.fetch_add(range.size()) + range.size()) / static_cast<double>(n));
    for (std::size_t a = range.begin(); a != range.end(); ++a) {
      if (sys.fixed[a] || -sys.s[a] > reach) continue;
      // Row a's missing neighbours lie within the stencil's reach of its own node: their sampled s
      // is searched from where that node would sit among the outside nodes.
      const auto near = static_cast<std::size_t>(std::lower_bound(outside_nodes.begin(), outside_nodes.end(), sys.points.nodes.nodes[a]) -
                                                 outside_nodes.begin());
      const auto outside = [&](const Coord& cj, const Vec3& xj) { return outside_distance(cj, xj, near); };
      // A point across a gap, as row a's side of Γ sees it: beyond its tangent plane.
      const auto across = [&](std::size_t b) {
        return sys.s[a] + dot(sys.normal[a], sys.points.nodes.position(b) - sys.points.nodes.position(a));
      };
      sys.layer[a] = lost_flux(sys, a, sys.s, outside, across);
    }
  });
  const auto outside_of_row = [&](std::size_t a, const Coord& c, const Vec3& x) {
    const auto near = static_cast<std::size_t>(std::lower_bound(outside_nodes.begin(), outside_nodes.end(), sys.points.nodes.nodes[a]) -
                                               outside_nodes.begin());
    return outside_distance(c, x, near);
  };
  if (split_by_face) {
    split_layer_by_face(sys, *domain.field, faces, face_reach, outside_of_row);
  } else if (spec.face_split && spec.formulation == Formulation::vc_local && d == 3) {
    for_each_row_with_terms(sys, [&](std::size_t a, std::vector<FaceTerm>& terms) {  // no faces known: a smooth Γ's thin parts by side
      split_layer_by_side(sys, *domain.field, a, outside_of_row, terms);
    });
  }
}

void SystemBuilder::kernel_layer() {
  const std::size_t n = sys.size();
  auto curvatures_at = [&](std::size_t a) -> std::array<double, 2> {
    if (domain.principal_curvatures) return domain.principal_curvatures(sys.points.nodes.position(a));
    return {0.0, 0.0};
  };
  BoundaryLayerOptions lo;
  lo.kernel = spec.layer_kernel;
  lo.epsilon = eps;
  lo.sigma = spec.sigma;
  const double support = layer_support(lo) * eps;
  for (std::size_t a = 0; a < n; ++a) {
    if (sys.fixed[a] || -sys.s[a] > support + h || sys.s[a] >= 0.0) continue;
    double value = 0.0;
    if (spec.cell_average) {
      const Vec3& nn = sys.normal[a];
      if (lo.kernel == LayerKernel::constant || lo.kernel == LayerKernel::ddm_clamp) {
        const std::array<double, 3> half{0.5 * h * std::abs(nn[0]), 0.5 * h * std::abs(nn[1]), 0.5 * h * std::abs(nn[2])};
        const double top = 0.0, bottom = -support;  // layer on bottom < s < top
        const double fraction = uniform_sum_cdf(half, d, top - sys.s[a], h) - uniform_sum_cdf(half, d, bottom - sys.s[a], h);
        value = fraction / support;
      } else {  // smooth kernels: tensor Gauss over the cell with s linear across it
        const std::array<double, 4> gx{-0.861136311594053, -0.339981043584856, 0.339981043584856, 0.861136311594053};
        const std::array<double, 4> gw{0.347854845137454, 0.652145154862546, 0.652145154862546, 0.347854845137454};
        const int nz = d >= 3 ? 4 : 1, ny = d >= 2 ? 4 : 1;
        for (int k = 0; k < nz; ++k)
          for (int j = 0; j < ny; ++j)
            for (int i = 0; i < 4; ++i) {
              const double wz = d >= 3 ? gw[static_cast<std::size_t>(k)] / 2 : 1.0, wy = d >= 2 ? gw[static_cast<std::size_t>(j)] / 2 : 1.0;
              const double w = gw[static_cast<std::size_t>(i)] / 2 * wy * wz;
              const double off = 0.5 * h *
                                 (gx[static_cast<std::size_t>(i)] * nn[0] + (d >= 2 ? gx[static_cast<std::size_t>(j)] * nn[1] : 0.0) +
                                  (d >= 3 ? gx[static_cast<std::size_t>(k)] * nn[2] : 0.0));
              value += w * boundary_layer(lo, sys.s[a] + off);
            }
      }
    } else {
      value = boundary_layer(lo, sys.s[a]);
    }
    if (spec.jacobian && value != 0.0) value /= std::max(0.05, jacobian_from_curvatures(curvatures_at(a), d, sys.s[a]));
    sys.layer[a] = value;
  }
}

void SystemBuilder::finish_layer() {
  const std::size_t n = sys.size();
  if (ranks) ranks->exchange(sys.part, sys.layer);  // the halo's from its owners (the output's shared planes read them)
  // Value regions take no flux; fixed points take no source. Data kinds present.
  for (std::size_t a = 0; a < n; ++a) {
    const BoundaryCondition& bc = sys.condition(sys.region[a]);
    if (sys.fixed[a]) {
      sys.layer[a] = 0.0;
      sys.source_weight[a] = 0.0;
      continue;
    }
    if (bc.kind == BoundaryKind::value) sys.layer[a] = 0.0;
    const bool owned = detail::owns(sys, a);  // sums and flags count each point on its own rank
    if (owned && sys.layer[a] < 0.0 && (bc.kind == BoundaryKind::robin || bc.kind == BoundaryKind::nonlinear)) {
      ++sys.negative_layer_points;
      sys.negative_layer_weight += sys.points.volume[a] * -sys.layer[a];
    }
    if (sys.layer[a] == 0.0) continue;
    if ((bc.kind == BoundaryKind::robin || bc.kind == BoundaryKind::nonlinear) && spec.reconstruct_boundary_value &&
        (spec.formulation == Formulation::vc_local || spec.formulation == Formulation::vc_nonlocal))
      sys.reconstruction_depth[a] = -sys.s[a];
    if (!owned) continue;
    sys.layer_sum += sys.points.volume[a] * sys.layer[a];
    if (bc.kind == BoundaryKind::robin) sys.has_robin = true;
    if (bc.kind == BoundaryKind::nonlinear) sys.has_nonlinear = true;
  }
  std::erase_if(sys.face_terms,
                [&](const FaceTerm& term) { return sys.fixed[term.point] || sys.condition(term.region).kind == BoundaryKind::value; });
  for (FaceTerm& term : sys.face_terms) {
    const BoundaryCondition& bc = sys.condition(term.region);
    if (!spec.reconstruct_boundary_value || (bc.kind != BoundaryKind::robin && bc.kind != BoundaryKind::nonlinear)) term.depth = 0.0;
    if (!detail::owns(sys, term.point)) continue;
    sys.layer_sum += sys.points.volume[term.point] * term.layer;
    sys.has_robin = sys.has_robin || bc.kind == BoundaryKind::robin;
    sys.has_nonlinear = sys.has_nonlinear || bc.kind == BoundaryKind::nonlinear;
  }
  if (ranks) {
    std::array<double, 5> totals{sys.layer_sum, static_cast<double>(sys.negative_layer_points), sys.negative_layer_weight, 0.0, 0.0};
    ranks->sum(totals);
    sys.layer_sum = totals[0];
    sys.negative_layer_points = static_cast<std::size_t>(totals[1]);
    sys.negative_layer_weight = totals[2];
    sys.has_robin = any_rank(sys.has_robin);
    sys.has_nonlinear = any_rank(sys.has_nonlinear);
  }
  sys.has_value = sys.fixed_count > 0;
  sys.pure_neumann = !sys.has_robin && !sys.has_nonlinear && !sys.has_value;
}

void SystemBuilder::average_nonlocally() {
  advance(Step::average_nonlocally, "average_nonlocally");
  const std::size_t n = sys.size();
  // vc-nonlocal: m_μ K_μ V_j weights of each layer point's average over Ω ∩ B_μ.
  if (spec.formulation == Formulation::vc_nonlocal) {
    const double mu = spec.mu > 0.0 ? spec.mu : delta;
    const Kernel avg = make_kernel(spec.averaging_kernel, d);
    if (!avg.has_sph())
      throw ParameterError("the averaging kernel K must be an SPH kernel (gaussian, quintic or linear), not '" + spec.averaging_kernel +
                           "'");
    const int reach = static_cast<int>(std::floor(mu / h + 1e-9));
    const int rz = d >= 3 ? reach : 0, ry = d >= 2 ? reach : 0;
    sys.average_begin.assign(n + 1, 0);
    for (std::size_t a = 0; a < n; ++a) {
      sys.average_begin[a + 1] = sys.average_begin[a];
      if (sys.layer[a] == 0.0) continue;
      const Coord c = sys.points.nodes.coord(a);
      double mass = 0.0;
      const auto first = sys.average_index.size();
      for (int k = -rz; k <= rz; ++k)
        for (int j = -ry; j <= ry; ++j)
          for (int i = -reach; i <= reach; ++i) {
            const double r = h * std::sqrt(static_cast<double>(i * i + j * j + k * k));
            if (r >= mu) continue;
            const std::int64_t b = sys.points.nodes.find_near({c[0] + i, c[1] + j, c[2] + k}, a);
            if (b < 0 || !sys.inside[static_cast<std::size_t>(b)]) continue;
            const double w = avg.sph(r / mu) * sys.points.volume[static_cast<std::size_t>(b)];
            if (w <= 0.0) continue;
            sys.average_index.push_back(static_cast<std::int32_t>(b));
            sys.average_weight.push_back(w);
            mass += w;
          }
      for (auto k = first; k < sys.average_weight.size(); ++k) sys.average_weight[k] /= mass;
      sys.average_begin[a + 1] = static_cast<std::int64_t>(sys.average_index.size());
    }
    stage("nonlocal averaging");
  }
}

}  // namespace nlgeo
