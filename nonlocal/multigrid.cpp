#include <tbb/parallel_sort.h>

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <array>
#include <cmath>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/detail/krylov.hpp>
#include <nlgeo/nonlocal/detail/parallel.hpp>
#include <nlgeo/nonlocal/detail/system_matrix.hpp>
#include <nlgeo/nonlocal/multigrid.hpp>
#include <nlgeo/nonlocal/solver.hpp>

namespace nlgeo {

namespace {

using detail::for_each;
using detail::max_of;
using Vector = std::vector<double>;

/// Chebyshev degree of every smoothing step and the coarsest level's size.
constexpr int kDegree = 2;
/// The smoother's interval is [λ/kRatio, λ]: measured at 10⁶ points (δ = 3h, degree 2), ratio
/// 4 takes 11 CG iterations, 10 takes 15 and 30 takes 26 (`nlgeo bench solve`).
constexpr double kRatio = 4.0;
constexpr std::size_t kCoarsest = 4000;

/// A level as the next coarser one reads it: its cells, the face weight and neighbour index
/// towards +e_k of each cell (−1: none), its diagonal part (mass, Robin, fixed neighbours) and the
/// cells that take no part (fixed points on level 0).
struct FinerView {
  const ActiveSet* cells = nullptr;
  std::array<const std::int32_t*, 3> up{};
  std::array<const double*, 3> weight{};
  const double* extra = nullptr;
  const char* excluded = nullptr;
  int dimension = 3;
};

/// For each active node, the index of its neighbour one cell along +e_axis (−1: none). Keys are
/// sorted and the neighbour's key is the node's plus a fixed stride, so a merge finds them all in
/// one pass per chunk (no search per node).
std::vector<std::int32_t> up_neighbours(const ActiveSet& act, int axis) {
  const std::size_t n = act.size();
  const auto& dims = act.grid.dims;
  const std::int64_t stride = axis == 0 ? 1 : axis == 1 ? dims[0] : static_cast<std::int64_t>(dims[0]) * dims[1];
  std::vector<std::int32_t> up(n, -1);
  constexpr std::size_t kChunk = 1 << 16;
  tbb::parallel_for(std::size_t{0}, (n + kChunk - 1) / kChunk, [&](std::size_t chunk) {
    const std::size_t begin = chunk * kChunk, end = std::min(n, begin + kChunk);
    auto j = static_cast<std::size_t>(std::lower_bound(act.nodes.begin(), act.nodes.end(), act.nodes[begin] + stride) - act.nodes.begin());
    for (std::size_t a = begin; a < end; ++a) {
      const std::int64_t target = act.nodes[a] + stride;
      while (j < n && act.nodes[j] < target) ++j;
      if (j < n && act.nodes[j] == target && act.coord(a)[static_cast<std::size_t>(axis)] + 1 < dims[static_cast<std::size_t>(axis)])
        up[a] = static_cast<std::int32_t>(j);
    }
  });
  return up;
}

/// Chebyshev smoothing of A x = b with the Jacobi preconditioner inv on [bound/kRatio, bound],
/// `degree` terms, from x = 0 (`zero_start`) or from x. r, d, ax are work vectors.
template <class Apply>
void chebyshev(std::size_t n, Apply&& apply, const Vector& inv, double bound, const Vector& b, Vector& x, bool zero_start, Vector& r,
               Vector& d, Vector& ax) {
  const double upper = bound, lower = bound / kRatio;
  const double theta = 0.5 * (upper + lower), delta = 0.5 * (upper - lower), sigma = theta / delta;
  double rho = 1.0 / sigma;
  if (zero_start) {
    for_each(n, [&](std::size_t i) { r[i] = b[i], x[i] = 0.0; });
  } else {
    apply(x, ax);
    for_each(n, [&](std::size_t i) { r[i] = b[i] - ax[i]; });
  }
  for_each(n, [&](std::size_t i) { d[i] = inv[i] * r[i] / theta; });
  for (int k = 0; k < kDegree; ++k) {
    for_each(n, [&](std::size_t i) { x[i] += d[i]; });
    if (k + 1 == kDegree) break;
    apply(d, ax);
    const double rho_new = 1.0 / (2.0 * sigma - rho);
    for_each(n, [&](std::size_t i) {
      r[i] -= ax[i];
      d[i] = rho_new * rho * d[i] + 2.0 * rho_new / delta * inv[i] * r[i];
    });
    rho = rho_new;
  }
}

}  // namespace

namespace detail {

/// One coarse level: a 7-point operator on aggregated cells.
struct CoarseLevel {
  ActiveSet cells;
  /// For each cell of the finer level, its aggregate here (−1: none); per cell here, its finer
  /// cells (CSR).
  std::vector<std::int32_t> parent;
  std::vector<std::int64_t> child_begin;
  std::vector<std::int32_t> children;
  /// Face neighbours and weights, slot 2k towards −e_k and 2k + 1 towards +e_k.
  std::array<std::vector<std::int32_t>, 6> neighbour;
  std::array<std::vector<double>, 6> weight;
  std::vector<double> extra, diag, inv;
  double bound = 2.0;
  mutable Vector b, x, r, d, ax;

  std::size_t size() const { return cells.size(); }
  void apply(const Vector& in, Vector& out) const {
    for_each(size(), [&](std::size_t i) {
      double y = diag[i] * in[i];
      for (int s = 0; s < 6; ++s) {
        const std::int32_t j = neighbour[static_cast<std::size_t>(s)][i];
        if (j >= 0) y -= weight[static_cast<std::size_t>(s)][i] * in[static_cast<std::size_t>(j)];
      }
      out[i] = y;
    });
  }
  FinerView view(int dimension) const {
    return {&cells,
            {neighbour[1].data(), neighbour[3].data(), neighbour[5].data()},
            {weight[1].data(), weight[3].data(), weight[5].data()},
            extra.data(),
            nullptr,
            dimension};
  }
};

}  // namespace detail

namespace {

using detail::CoarseLevel;

/// The aggregates of `fine` (2 × 2 × 2 cells along the used axes) and their operator: face weights
/// half the sum of the crossing finer weights, the diagonal parts summed.
std::unique_ptr<CoarseLevel> coarsen(const FinerView& fine) {
  auto level = std::make_unique<CoarseLevel>();
  const ActiveSet& act = *fine.cells;
  const std::size_t n = act.size();
  UniformGrid grid = act.grid;
  grid.spacing *= 2.0;
  for (int k = 0; k < fine.dimension; ++k) grid.dims[static_cast<std::size_t>(k)] = (act.grid.dims[static_cast<std::size_t>(k)] + 1) / 2;
  auto key_of = [&](std::size_t a) {
    Coord c = act.coord(a);
    for (int& v : c) v /= 2;
    return grid.linear_index(c);
  };
  std::vector<std::int64_t> keys;
  keys.reserve(n);
  for (std::size_t a = 0; a < n; ++a)
    if (fine.excluded == nullptr || !fine.excluded[a]) keys.push_back(key_of(a));
  tbb::parallel_sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  level->cells.grid = grid;
  level->cells.nodes = std::move(keys);
  const std::size_t m = level->size();
  level->parent.assign(n, -1);
  for_each(n, [&](std::size_t a) {
    if (fine.excluded != nullptr && fine.excluded[a]) return;
    const auto& nodes = level->cells.nodes;
    level->parent[a] = static_cast<std::int32_t>(std::lower_bound(nodes.begin(), nodes.end(), key_of(a)) - nodes.begin());
  });
  level->child_begin.assign(m + 1, 0);
  for (std::int32_t p : level->parent)
    if (p >= 0) ++level->child_begin[static_cast<std::size_t>(p) + 1];
  for (std::size_t i = 0; i < m; ++i) level->child_begin[i + 1] += level->child_begin[i];
  level->children.resize(static_cast<std::size_t>(level->child_begin[m]));
  std::vector<std::int64_t> fill(level->child_begin.begin(), level->child_begin.end() - 1);
  for (std::size_t a = 0; a < n; ++a)
    if (level->parent[a] >= 0)
      level->children[static_cast<std::size_t>(fill[static_cast<std::size_t>(level->parent[a])]++)] = static_cast<std::int32_t>(a);
  for (auto& v : level->neighbour) v.assign(m, -1);
  for (auto& v : level->weight) v.assign(m, 0.0);
  level->extra.assign(m, 0.0);
  for_each(m, [&](std::size_t i) {
    for (auto c = level->child_begin[i]; c < level->child_begin[i + 1]; ++c) {
      const auto a = static_cast<std::size_t>(level->children[static_cast<std::size_t>(c)]);
      level->extra[i] += fine.extra[a];
      for (int k = 0; k < fine.dimension; ++k) {
        const std::int32_t j = fine.up[static_cast<std::size_t>(k)][a];
        if (j < 0) continue;
        const std::int32_t pj = level->parent[static_cast<std::size_t>(j)];
        if (pj < 0 || pj == static_cast<std::int32_t>(i)) continue;
        level->neighbour[static_cast<std::size_t>(2 * k + 1)][i] = pj;
        level->weight[static_cast<std::size_t>(2 * k + 1)][i] += 0.5 * fine.weight[static_cast<std::size_t>(k)][a];
      }
    }
  });
  for_each(m, [&](std::size_t i) {  // the −e_k side mirrors the +e_k side of the neighbour below
    for (int k = 0; k < fine.dimension; ++k) {
      const std::int32_t j = level->neighbour[static_cast<std::size_t>(2 * k + 1)][i];
      if (j < 0) continue;
      level->neighbour[static_cast<std::size_t>(2 * k)][static_cast<std::size_t>(j)] = static_cast<std::int32_t>(i);
      level->weight[static_cast<std::size_t>(2 * k)][static_cast<std::size_t>(j)] = level->weight[static_cast<std::size_t>(2 * k + 1)][i];
    }
  });
  level->diag.assign(m, 0.0);
  level->inv.assign(m, 0.0);
  for_each(m, [&](std::size_t i) {
    double w = 0.0;
    for (const auto& s : level->weight) w += s[i];
    level->diag[i] = level->extra[i] + w;
    level->inv[i] = level->diag[i] > 0.0 ? 1.0 / level->diag[i] : 0.0;
  });
  // Gershgorin for D⁻¹S: (diag + Σ w) / diag ≤ 2.
  level->bound =
      max_of(m, [&](std::size_t i) { return level->diag[i] > 0.0 ? (2.0 * level->diag[i] - level->extra[i]) / level->diag[i] : 0.0; });
  for (Vector* v : {&level->b, &level->x, &level->r, &level->d, &level->ax}) v->assign(m, 0.0);
  return level;
}

}  // namespace

struct MultigridPreconditioner::Impl {
  const System& sys;
  double sigma, tau;
  const Vector diag_d;  // a copy: callers' linearisations are temporaries
  Vector inv;           // 1 / M_ii on free points, 0 on fixed
  double bound = 2.0;
  std::vector<std::unique_ptr<CoarseLevel>> levels;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> coarsest;
  mutable Vector r, d, ax, lx;

  Impl(const System& s, double sg, double t, const Vector& dd) : sys(s), sigma(sg), tau(t), diag_d(dd) {}

  /// out = M in on the free points (0 on fixed).
  void apply_m(const Vector& in, Vector& out) const { detail::apply_system_matrix(sys, sigma, tau, diag_d, in, out, lx); }

  void build_level0() {
    const std::size_t n = sys.size();
    inv = detail::system_inverse_diagonal(sys, sigma, tau, diag_d);
    // λ_max(D⁻¹M): D⁻¹M is self-adjoint in the D inner product, D = 1/inv.
    Vector weight(n, 0.0);
    for_each(n, [&](std::size_t a) { weight[a] = inv[a] > 0.0 ? 1.0 / inv[a] : 0.0; });
    Vector mq(n);
    const detail::RitzValue top = detail::lanczos_largest(
        n,
        [&](const Vector& q, Vector& out) {
          apply_m(q, mq);
          for_each(n, [&](std::size_t a) { out[a] = inv[a] * mq[a]; });
        },
        weight, 12);
    const double lambda = top.theta + top.residual;
    bound = lambda > 0.0 ? 1.1 * lambda : 2.0;
  }

  /// Level 0's work vectors, allocated once the hierarchy is built (so they never coincide with
  /// its temporaries).
  void allocate_work() {
    for (Vector* w : {&r, &d, &ax, &lx}) w->assign(sys.size(), 0.0);
  }

  /// The 7-point surrogate of M on the points, as the first aggregation reads it.
  std::unique_ptr<CoarseLevel> first_coarse_level() const {
    const std::size_t n = sys.size();
    const ActiveSet& act = sys.points.nodes;
    const int dim = sys.dimension;
    const double h = act.grid.spacing, cell = std::pow(h, dim), face = tau * std::pow(h, dim - 2);
    const auto& v = sys.points.volume;
    const auto& kappa = sys.kappa;
    std::array<std::vector<std::int32_t>, 3> up;
    std::array<Vector, 3> weight;
    Vector extra(n, 0.0), dirichlet(n, 0.0);
    for (int k = 0; k < dim; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      up[kk] = up_neighbours(act, k);
      weight[kk].assign(n, 0.0);
      std::vector<std::int32_t> down(n, -1);
      for_each(n, [&](std::size_t a) {
        if (up[kk][a] >= 0) down[static_cast<std::size_t>(up[kk][a])] = static_cast<std::int32_t>(a);
      });
      for_each(n, [&](std::size_t a) {
        if (sys.fixed[a]) return;
        bool up_cut = false;
        for (const std::int32_t j : {up[kk][a], down[a]}) {
          if (j < 0) continue;  // outside Ω: no flux (the Neumann side)
          const auto b = static_cast<std::size_t>(j);
          if (sys.cut(a, b)) {  // across a gap of the outside: no flux either
            up_cut = up_cut || j == up[kk][a];
            continue;
          }
          const double w = face * 0.5 * (kappa[a] + kappa[b]) * std::min(v[a], v[b]) / cell;
          if (sys.fixed[b])
            dirichlet[a] += w;  // a fixed neighbour: its value is data
          else if (j == up[kk][a])
            weight[kk][a] = w;
        }
        if (up[kk][a] >= 0 && (up_cut || sys.fixed[static_cast<std::size_t>(up[kk][a])])) up[kk][a] = -1;
      });
    }
    for_each(n, [&](std::size_t a) {
      if (!sys.fixed[a]) extra[a] = v[a] * (sigma + tau * diag_d[a]) + dirichlet[a];
    });
    FinerView view{&act,
                   {up[0].data(), up[1].data(), up[2].data()},
                   {weight[0].data(), weight[1].data(), weight[2].data()},
                   extra.data(),
                   sys.fixed.data(),
                   dim};
    if (dim < 3) view.up[2] = nullptr;
    if (dim < 2) view.up[1] = nullptr;
    return coarsen(view);
  }

  void build_coarsest() {
    const CoarseLevel& c = *levels.back();
    const std::size_t m = c.size();
    std::vector<Eigen::Triplet<double>> entries;
    const double shift = 1e-12 * max_of(m, [&](std::size_t i) { return c.diag[i]; });  // pure Neumann: S is singular
    for (std::size_t i = 0; i < m; ++i) {
      entries.emplace_back(static_cast<int>(i), static_cast<int>(i), c.diag[i] + shift);
      for (int s = 0; s < 6; ++s) {
        const std::int32_t j = c.neighbour[static_cast<std::size_t>(s)][i];
        if (j >= 0) entries.emplace_back(static_cast<int>(i), j, -c.weight[static_cast<std::size_t>(s)][i]);
      }
    }
    Eigen::SparseMatrix<double> a(static_cast<Eigen::Index>(m), static_cast<Eigen::Index>(m));
    a.setFromTriplets(entries.begin(), entries.end());
    coarsest.compute(a);
    if (coarsest.info() != Eigen::Success) throw ConvergenceError("multigrid: the coarsest level's factorisation failed");
  }

  /// x_l = V-cycle on level l ≥ 1 for the right side levels[l−1]->b.
  void cycle(std::size_t l) const {
    const CoarseLevel& c = *levels[l];
    if (l + 1 == levels.size()) {
      Eigen::Map<const Eigen::VectorXd> b(c.b.data(), static_cast<Eigen::Index>(c.size()));
      Eigen::Map<Eigen::VectorXd>(c.x.data(), static_cast<Eigen::Index>(c.size())) = coarsest.solve(b);
      return;
    }
    auto apply = [&c](const Vector& in, Vector& out) { c.apply(in, out); };
    chebyshev(c.size(), apply, c.inv, c.bound, c.b, c.x, true, c.r, c.d, c.ax);
    c.apply(c.x, c.ax);
    for_each(c.size(), [&](std::size_t i) { c.r[i] = c.b[i] - c.ax[i]; });
    descend(c.r, l + 1);
    cycle(l + 1);
    ascend(c.x, l + 1);
    chebyshev(c.size(), apply, c.inv, c.bound, c.b, c.x, false, c.r, c.d, c.ax);
  }

  /// levels[l]->b = Σ over each aggregate of the finer level's residual.
  void descend(const Vector& residual, std::size_t l) const {
    const CoarseLevel& c = *levels[l];
    for_each(c.size(), [&](std::size_t i) {
      double s = 0.0;
      for (auto k = c.child_begin[i]; k < c.child_begin[i + 1]; ++k)
        s += residual[static_cast<std::size_t>(c.children[static_cast<std::size_t>(k)])];
      c.b[i] = s;
    });
  }

  /// x_finer += the correction of levels[l] at each finer cell's aggregate.
  void ascend(Vector& x, std::size_t l) const {
    const CoarseLevel& c = *levels[l];
    for_each(c.parent.size(), [&](std::size_t a) {
      if (c.parent[a] >= 0) x[a] += c.x[static_cast<std::size_t>(c.parent[a])];
    });
  }
};

MultigridPreconditioner::MultigridPreconditioner(const System& system, double sigma, double tau, const std::vector<double>& diag)
    : impl_(std::make_unique<Impl>(system, sigma, tau, diag)) {
  if (!(tau > 0.0) || !(sigma >= 0.0)) throw ParameterError("multigrid: needs tau > 0 and sigma >= 0");
  if (diag.size() != system.size()) throw ParameterError("multigrid: the diagonal has the wrong size");
  impl_->build_level0();
  // levels[0] is a placeholder for the points themselves; levels[1] the first aggregates.
  impl_->levels.push_back(nullptr);
  impl_->levels.push_back(impl_->first_coarse_level());
  while (impl_->levels.back()->size() > kCoarsest && impl_->levels.size() < 24) {
    const CoarseLevel& last = *impl_->levels.back();
    auto next = coarsen(last.view(system.dimension));
    if (next->size() * 10 > last.size() * 9) break;  // no longer shrinking
    impl_->levels.push_back(std::move(next));
  }
  impl_->build_coarsest();
  impl_->allocate_work();
}

MultigridPreconditioner::~MultigridPreconditioner() = default;

void MultigridPreconditioner::apply(const std::vector<double>& r, std::vector<double>& z) const {
  const Impl& m = *impl_;
  const std::size_t n = m.sys.size();
  z.resize(n);
  auto apply_m = [&m](const Vector& in, Vector& out) { m.apply_m(in, out); };
  chebyshev(n, apply_m, m.inv, m.bound, r, z, true, m.r, m.d, m.ax);
  m.apply_m(z, m.ax);
  // The residual after pre-smoothing, in m.r (the smoother's own residual is not read again: the
  // post-smoother recomputes it).
  for_each(n, [&](std::size_t a) { m.r[a] = m.sys.fixed[a] ? 0.0 : r[a] - m.ax[a]; });
  m.descend(m.r, 1);
  m.cycle(1);
  m.ascend(z, 1);
  chebyshev(n, apply_m, m.inv, m.bound, r, z, false, m.r, m.d, m.ax);
}

std::vector<std::size_t> MultigridPreconditioner::level_sizes() const {
  std::vector<std::size_t> out{impl_->sys.size() - impl_->sys.fixed_count};
  for (std::size_t l = 1; l < impl_->levels.size(); ++l) out.push_back(impl_->levels[l]->size());
  return out;
}

double MultigridPreconditioner::smoother_bound() const { return impl_->bound; }

}  // namespace nlgeo
