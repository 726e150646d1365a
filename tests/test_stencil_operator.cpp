// The matrix-free nonlocal operator on a ball's grid points: exact mass conservation, symmetry,
// sign, and exactness on quadratics (with variable κ: on ∇·(κ∇u) for linear κ) in the interior;
// matrix-free = assembled = brute force (every stencil offset looked up), with variable κ and
// reduced (cut-cell) volumes, on balls, discs, intervals and random point sets with holes;
// determinism across thread counts; storage per point; diagonal and Gershgorin bound.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <limits>
#include <map>
#include <random>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/distributed.hpp>
#include <nlgeo/nonlocal/kernels.hpp>
#include <nlgeo/nonlocal/stencil_operator.hpp>

namespace nlgeo {
namespace {

struct Ball {
  PointSet points;
  Stencil stencil;
};

/// Cell centres of a grid of spacing h inside the ball |x − c| < R, with the quintic stencil at δ = 3h.
Ball make_ball(double h, int dimension, bool moment_correction = true) {
  const double R = 0.5;
  const int n = static_cast<int>(std::ceil(2.0 * R / h)) + 2;
  UniformGrid g;
  g.dimension = dimension;
  g.spacing = h;
  g.origin = {-R - h + 0.5 * h, dimension >= 2 ? -R - h + 0.5 * h : 0.0, dimension >= 3 ? -R - h + 0.5 * h : 0.0};
  g.dims = {n, dimension >= 2 ? n : 1, dimension >= 3 ? n : 1};
  Ball b{points_inside(g, [R](const Vec3& x) { return norm(x) - R; }), {}};
  const Kernel quintic = make_kernel("quintic", dimension);
  b.stencil = build_stencil({.dimension = dimension, .spacing = h, .horizon = 3.0 * h, .moment_correction = moment_correction},
                            [&quintic](double r) { return quintic.value(r); });
  return b;
}

std::vector<double> sample(const PointSet& p, const std::function<double(const Vec3&)>& f) {
  std::vector<double> v(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) v[i] = f(p.nodes.position(i));
  return v;
}

double volume_dot(const PointSet& p, const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) s += p.volume[i] * a[i] * b[i];
  return s;
}

/// Cut-cell-like volumes: V_i = h^d (0.3 + 0.7 frac) with a random frac for the points within 2h of
/// the sphere |x| = 0.5, h^d elsewhere.
void reduce_volumes_near_boundary(PointSet& p, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double h = p.nodes.grid.spacing, cell = p.nodes.grid.cell_volume();
  for (std::size_t i = 0; i < p.size(); ++i)
    if (norm(p.nodes.position(i)) > 0.5 - 2.0 * h) p.volume[i] = cell * (0.3 + 0.7 * u01(rng));
}

std::vector<double> random_values(std::size_t n, double lo, double hi, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> dist(lo, hi);
  std::vector<double> v(n);
  for (double& x : v) x = dist(rng);
  return v;
}

/// Points: a random 70% of the nodes of a small box grid (holes, partial lines, points on every
/// grid edge), with some reduced volumes.
PointSet random_points(int dimension, std::uint64_t seed) {
  UniformGrid g;
  g.dimension = dimension;
  g.spacing = 0.1;
  g.dims = {dimension == 1 ? 90 : 13, dimension >= 2 ? 12 : 1, dimension >= 3 ? 11 : 1};
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  PointSet p;
  p.nodes.grid = g;
  for (std::int64_t i = 0; i < g.node_count(); ++i)
    if (u01(rng) < 0.7) p.nodes.nodes.push_back(i);
  p.volume.assign(p.size(), g.cell_volume());
  for (double& v : p.volume)
    if (u01(rng) < 0.2) v *= 0.3 + 0.7 * u01(rng);
  return p;
}

/// The operator's rows by brute force: every stencil offset of every point looked up with
/// ActiveSet::find; a_ij = ψ_ij w_o V_j/h^d, the diagonal −Σ_j a_ij in stencil (= column) order.
std::vector<std::map<std::int64_t, double>> brute_force_rows(const PointSet& p, const Stencil& stencil, const std::vector<double>& kappa) {
  const double cell = p.nodes.grid.cell_volume();
  std::vector<std::map<std::int64_t, double>> rows(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Coord c = p.nodes.coord(i);
    double diagonal = 0.0;
    for (const StencilOffset& o : stencil.offsets) {
      const std::int64_t j = p.nodes.find({c[0] + o.offset[0], c[1] + o.offset[1], c[2] + o.offset[2]});
      if (j < 0) continue;
      const auto uj = static_cast<std::size_t>(j);
      double a = (kappa.empty() ? 2.0 : kappa[i] + kappa[uj]) * o.weight;
      if (p.volume[uj] != cell) a *= p.volume[uj] / cell;
      rows[i][j] = a;
      diagonal -= a;
    }
    rows[i][static_cast<std::int64_t>(i)] = diagonal;
  }
  return rows;
}

Stencil quintic_stencil(int dimension, double h) {
  const Kernel quintic = make_kernel("quintic", dimension);
  return build_stencil({.dimension = dimension, .spacing = h, .horizon = 3.0 * h, .moment_correction = true},
                       [&quintic](double r) { return quintic.value(r); });
}

/// max_i |x_i − y_i| / max_i |y_i|.
double relative_difference(const std::vector<double>& x, const Eigen::VectorXd& y) {
  double worst = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    worst = std::max(worst, std::abs(x[i] - y[static_cast<Eigen::Index>(i)]));
    scale = std::max(scale, std::abs(y[static_cast<Eigen::Index>(i)]));
  }
  return worst / scale;
}

TEST(StencilOperator, ConservesMassToRoundOff) {
  // Σ_i V_i (L u)_i = 0 for any u: the discrete nonlocal divergence theorem (paper section 4).
  for (int d = 1; d <= 3; ++d) {
    const Ball b = make_ball(d == 3 ? 1.0 / 24.0 : 1.0 / 64.0, d);
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u01(-1.0, 1.0);
    std::vector<double> u(b.points.size()), kappa(b.points.size());
    double scale = 0.0;
    for (std::size_t i = 0; i < u.size(); ++i) {
      u[i] = u01(rng);
      kappa[i] = 1.5 + u01(rng);
    }
    for (const bool variable : {false, true}) {
      const StencilOperator op(b.points, b.stencil, variable ? kappa : std::vector<double>{});
      std::vector<double> lu;
      op.apply(u, lu);
      for (std::size_t i = 0; i < lu.size(); ++i) scale += b.points.volume[i] * std::abs(lu[i]);
      EXPECT_LT(std::abs(op.mass_of_apply(u)), 1e-13 * scale) << "d = " << d << (variable ? ", variable kappa" : "");
    }
  }
}

TEST(StencilOperator, IsSymmetricAndNegativeSemidefiniteInTheVolumeInnerProduct) {
  const Ball b = make_ball(1.0 / 20.0, 3);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u01(-1.0, 1.0);
  std::vector<double> u(b.points.size()), v(b.points.size()), kappa(b.points.size());
  for (std::size_t i = 0; i < u.size(); ++i) {
    u[i] = u01(rng);
    v[i] = u01(rng);
    kappa[i] = 1.0 + 0.5 * u01(rng);
  }
  const StencilOperator op(b.points, b.stencil, kappa);
  std::vector<double> lu, lv;
  op.apply(u, lu);
  op.apply(v, lv);
  const double uv = volume_dot(b.points, v, lu), vu = volume_dot(b.points, u, lv);
  EXPECT_NEAR(uv, vu, 1e-12 * (std::abs(uv) + std::abs(vu)));
  EXPECT_LT(volume_dot(b.points, u, lu), 0.0);  // −⟨u, L u⟩ is the nonlocal energy
}

TEST(StencilOperator, IsExactOnQuadraticsInTheInteriorWithMomentCorrection) {
  // Rows whose whole stencil lies inside: L u = ∇·(κ∇u) exactly for quadratic u and linear κ
  // (odd moments vanish by symmetry, the second moment is 1 after the correction).
  for (int d = 1; d <= 3; ++d) {
    const Ball b = make_ball(d == 3 ? 1.0 / 20.0 : 1.0 / 40.0, d);
    const auto u = [](const Vec3& x) { return 1.2 * x[0] * x[0] - 0.4 * x[1] * x[1] + 0.7 * x[2] * x[2] + 0.3 * x[0] * x[1] - x[2]; };
    const auto kappa_of = [](const Vec3& x) { return 2.0 + 0.5 * x[0] - 0.3 * x[1] + 0.2 * x[2]; };
    // ∇·(κ∇u) = κΔu + ∇κ·∇u
    const auto exact = [&](const Vec3& x) {
      const double lap = 2.0 * 1.2 + (d >= 2 ? 2.0 * -0.4 : 0.0) + (d >= 3 ? 2.0 * 0.7 : 0.0);
      const Vec3 grad{2.4 * x[0] + 0.3 * x[1], -0.8 * x[1] + 0.3 * x[0], 1.4 * x[2] - 1.0};
      const Vec3 gk{0.5, d >= 2 ? -0.3 : 0.0, d >= 3 ? 0.2 : 0.0};
      return kappa_of(x) * lap + dot(gk, grad);
    };
    const StencilOperator op(b.points, b.stencil, sample(b.points, kappa_of));
    std::vector<double> lu;
    op.apply(sample(b.points, u), lu);
    const std::size_t full = b.stencil.offsets.size();
    std::int64_t checked = 0;
    double worst = 0.0;
    for (std::size_t i = 0; i < b.points.size(); ++i) {
      const Vec3 x = b.points.nodes.position(i);
      if (norm(x) > 0.5 - 3.0 * b.stencil.spacing - 1e-12) continue;  // the stencil reaches the boundary
      worst = std::max(worst, std::abs(lu[i] - exact(x)));
      ++checked;
    }
    EXPECT_GT(checked, 10) << "d = " << d;
    EXPECT_LT(worst, 1e-9) << "d = " << d;
    EXPECT_GT(op.interior_rows(), 0);
    EXPECT_LE(op.neighbour_count(), static_cast<std::int64_t>(full * b.points.size()));
  }
}

TEST(StencilOperator, AssembledMatrixIsTheSameOperatorAndExactlySymmetric) {
  for (int d = 1; d <= 3; ++d) {
    const Ball b = make_ball(d == 3 ? 1.0 / 20.0 : 1.0 / 40.0, d);
    std::mt19937_64 rng(21);
    std::uniform_real_distribution<double> u01(-1.0, 1.0);
    std::vector<double> u(b.points.size()), kappa(b.points.size());
    for (std::size_t i = 0; i < u.size(); ++i) {
      u[i] = u01(rng);
      kappa[i] = 1.0 + 0.5 * u01(rng);
    }
    const StencilOperator op(b.points, b.stencil, kappa);
    const auto a = op.assemble();
    EXPECT_EQ(a.nonZeros(), op.neighbour_count() + static_cast<std::int64_t>(b.points.size()));
    std::vector<double> lu;
    op.apply(u, lu);
    const Eigen::Map<const Eigen::VectorXd> uv(u.data(), static_cast<Eigen::Index>(u.size()));
    const Eigen::VectorXd au = a * uv;
    double worst = 0.0, scale = 0.0;
    for (std::size_t i = 0; i < lu.size(); ++i) {
      worst = std::max(worst, std::abs(au[static_cast<Eigen::Index>(i)] - lu[i]));
      scale = std::max(scale, std::abs(lu[i]));
    }
    EXPECT_LT(worst, 1e-12 * scale) << "d = " << d;
    const Eigen::SparseMatrix<double, Eigen::RowMajor, std::int64_t> transposed = a.transpose();
    EXPECT_EQ((a - transposed).norm(), 0.0) << "d = " << d;  // ψ and w are symmetric bit for bit
    for (std::int64_t row = 0; row < a.outerSize(); ++row) {
      std::int64_t previous = -1;
      for (decltype(a)::InnerIterator it(a, row); it; ++it) {
        EXPECT_GT(it.col(), previous) << "columns ascending in row " << row;
        previous = it.col();
      }
    }
  }
}

TEST(StencilOperator, NeighboursNeverWrapAroundTheGridEdges) {
  // Every node of a small box grid is a point, so linear-index offsets that run off one side
  // would land on the other; the neighbour count must be exactly the in-grid offsets.
  UniformGrid g;
  g.dimension = 3;
  g.spacing = 0.1;
  g.dims = {7, 7, 8};
  const PointSet points = points_inside(g, [](const Vec3&) { return -1.0; });
  const Stencil stencil = build_stencil({.dimension = 3, .spacing = 0.1, .horizon = 0.3, .moment_correction = true},
                                        [](double r) { return r <= 1.0 ? 9.0 / (4.0 * 3.141592653589793) : 0.0; });
  std::int64_t expected = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Coord c = points.nodes.coord(i);
    for (const StencilOffset& o : stencil.offsets)
      expected += g.contains({c[0] + o.offset[0], c[1] + o.offset[1], c[2] + o.offset[2]}) ? 1 : 0;
  }
  const StencilOperator op(points, stencil);
  EXPECT_EQ(op.neighbour_count(), expected);
  EXPECT_EQ(op.interior_rows(), 2);  // only (3, 3, 3) and (3, 3, 4) keep all 122 neighbours in a 7×7×8 box
}

TEST(StencilOperator, OneAndTwoThreadsGiveIdenticalResults) {
  Ball b = make_ball(1.0 / 24.0, 3);
  const std::vector<double> u = sample(b.points, [](const Vec3& x) { return std::sin(3.0 * x[0]) * std::cos(2.0 * x[1]) + x[2]; });
  const std::vector<double> kappa = random_values(b.points.size(), 0.5, 2.0, 61);
  for (const bool reduced : {false, true}) {
    if (reduced) reduce_volumes_near_boundary(b.points, 67);
    for (const bool variable : {false, true}) {
      struct Result {
        std::vector<double> lu, diagonal, values;
        double bound;
      };
      auto run = [&](int threads) {
        tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
        const StencilOperator op(b.points, b.stencil, variable ? kappa : std::vector<double>{});
        Result r;
        op.apply(u, r.lu);
        r.diagonal = op.diagonal();
        const SparseRowMatrix a = op.assemble();
        r.values.assign(a.valuePtr(), a.valuePtr() + a.nonZeros());
        r.bound = op.row_sum_bound();
        return r;
      };
      const Result one = run(1), two = run(2);
      EXPECT_EQ(one.lu, two.lu) << (variable ? "variable kappa" : "kappa = 1") << (reduced ? ", reduced volumes" : "");
      EXPECT_EQ(one.diagonal, two.diagonal);
      EXPECT_EQ(one.values, two.values);
      EXPECT_EQ(one.bound, two.bound);
    }
  }
}

TEST(StencilOperator, PiecewiseConstantKappaTakesTheUniformRowsExactly) {
  // Rows whose whole window has one κ take the uniform form κ_i Σ (2w) u (no κ_j loads): they must
  // be the same operator as the assembled matrix, and with κ ≡ 1 the same bits as the κ-free one.
  Ball b = make_ball(1.0 / 32.0, 3);
  reduce_volumes_near_boundary(b.points, 5);
  const std::vector<double> u = random_values(b.points.size(), -1.0, 1.0, 17);
  const std::vector<double> noise = random_values(b.points.size(), 0.5, 2.0, 19);
  std::vector<double> kappa(b.points.size());
  for (std::size_t i = 0; i < kappa.size(); ++i) {
    const Vec3 x = b.points.nodes.position(i);
    kappa[i] = norm(x) > 0.4 ? noise[i] : x[0] > 0.05 ? 2.5 : 1.0;  // two plateaus, a random shell
  }
  const StencilOperator op(b.points, b.stencil, kappa);
  std::vector<double> lu;
  op.apply(u, lu);
  const SparseRowMatrix a = op.assemble();
  const Eigen::VectorXd au = a * Eigen::Map<const Eigen::VectorXd>(u.data(), static_cast<Eigen::Index>(u.size()));
  EXPECT_LT(relative_difference(lu, au), 1e-13);
  std::int64_t mismatches = 0;
  for (std::size_t i = 0; i < kappa.size(); ++i)
    mismatches += op.diagonal()[i] != a.coeff(static_cast<std::int64_t>(i), static_cast<std::int64_t>(i));
  EXPECT_EQ(mismatches, 0);

  const StencilOperator ones(b.points, b.stencil, std::vector<double>(b.points.size(), 1.0)), free(b.points, b.stencil);
  std::vector<double> l1, l0;
  ones.apply(u, l1);
  free.apply(u, l0);
  EXPECT_EQ(l1, l0);
  EXPECT_EQ(ones.diagonal(), free.diagonal());
}

TEST(StencilOperator, MatrixFreeAndAssembledAgreeWithBruteForceOnRandomPointSets) {
  // Holes and grid edges give rows with several segments per stencil line and short runs: the
  // run tables must find exactly the neighbours a lookup of every offset finds.
  for (int d = 1; d <= 3; ++d)
    for (const bool variable : {false, true}) {
      const PointSet p = random_points(d, 40 + static_cast<std::uint64_t>(d));
      const Stencil stencil = quintic_stencil(d, p.nodes.grid.spacing);
      const std::vector<double> kappa = variable ? random_values(p.size(), 0.5, 2.0, 7) : std::vector<double>{};
      const StencilOperator op(p, stencil, kappa);
      const auto rows = brute_force_rows(p, stencil, kappa);
      const SparseRowMatrix a = op.assemble();
      std::int64_t entries = 0;
      for (const auto& row : rows) entries += static_cast<std::int64_t>(row.size());
      ASSERT_EQ(a.nonZeros(), entries) << "d = " << d;
      EXPECT_EQ(op.neighbour_count(), entries - static_cast<std::int64_t>(p.size()));
      std::int64_t mismatches = 0;
      for (std::int64_t i = 0; i < a.outerSize(); ++i)
        for (SparseRowMatrix::InnerIterator it(a, i); it; ++it) {
          const auto found = rows[static_cast<std::size_t>(i)].find(it.col());
          if (found == rows[static_cast<std::size_t>(i)].end() || found->second != it.value()) ++mismatches;  // bit for bit
        }
      EXPECT_EQ(mismatches, 0) << "d = " << d << (variable ? ", variable kappa" : "");
      const std::vector<double> u = random_values(p.size(), -1.0, 1.0, 11);
      std::vector<double> lu;
      op.apply(u, lu);
      const Eigen::VectorXd au = a * Eigen::Map<const Eigen::VectorXd>(u.data(), static_cast<Eigen::Index>(u.size()));
      EXPECT_LT(relative_difference(lu, au), 1e-13) << "d = " << d << (variable ? ", variable kappa" : "");
    }
}

/// Every pair of `p` within the stencil that straddles the plane x = 0, both ways round, sorted.
std::vector<CutPair> pairs_across_the_plane_x0(const PointSet& p, const Stencil& stencil) {
  std::vector<CutPair> cut;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Coord c = p.nodes.coord(i);
    for (std::size_t o = 0; o < stencil.offsets.size(); ++o) {
      const auto& step = stencil.offsets[o].offset;
      const std::int64_t j = p.nodes.find({c[0] + step[0], c[1] + step[1], c[2] + step[2]});
      if (j >= 0 && (p.nodes.position(i)[0] < 0.0) != (p.nodes.position(static_cast<std::size_t>(j))[0] < 0.0))
        cut.push_back({static_cast<std::int32_t>(i), static_cast<std::int32_t>(j), static_cast<std::int32_t>(o)});
    }
  }
  std::sort(cut.begin(), cut.end());
  return cut;
}

// A cut pair is a missing neighbour of both its rows: the operator is the brute-force sum over the
// pairs left, stays symmetric in the V inner product (mass to round-off), and two halves cut
// apart do not exchange anything (a step between them is a steady state).
TEST(StencilOperator, CutPairsAreMissingNeighboursOfBothRows) {
  Ball b = make_ball(1.0 / 16.0, 3);
  reduce_volumes_near_boundary(b.points, 5);
  const std::vector<double> kappa = random_values(b.points.size(), 0.5, 2.0, 19);
  const std::vector<CutPair> cut = pairs_across_the_plane_x0(b.points, b.stencil);
  ASSERT_GT(cut.size(), 1000U);
  const StencilOperator whole(b.points, b.stencil, kappa);
  const StencilOperator op(b.points, b.stencil, {.kappa = kappa, .allow_zero_kappa = false, .cut = cut});
  EXPECT_EQ(op.cut_count(), cut.size());
  EXPECT_EQ(op.neighbour_count(), whole.neighbour_count() - static_cast<std::int64_t>(cut.size()));
  // The brute-force rows with the pairs across x = 0 taken out.
  auto rows = brute_force_rows(b.points, b.stencil, kappa);
  for (const CutPair& c : cut) {
    auto& row = rows[static_cast<std::size_t>(c.row)];
    row[c.row] += row.at(c.column);
    row.erase(c.column);
  }
  const std::vector<double> u = random_values(b.points.size(), -1.0, 1.0, 23);
  std::vector<double> lu;
  op.apply(u, lu);
  Eigen::VectorXd expected(static_cast<Eigen::Index>(u.size()));
  for (std::size_t i = 0; i < u.size(); ++i) {
    double sum = 0.0;
    for (const auto& [j, a] : rows[i]) sum += a * u[static_cast<std::size_t>(j)];
    expected[static_cast<Eigen::Index>(i)] = sum;
  }
  EXPECT_LT(relative_difference(lu, expected), 1e-13);
  const SparseRowMatrix a = op.assemble();
  const Eigen::VectorXd au = a * Eigen::Map<const Eigen::VectorXd>(u.data(), static_cast<Eigen::Index>(u.size()));
  EXPECT_LT(relative_difference(lu, au), 1e-13);
  for (std::size_t i = 0; i < u.size(); ++i) EXPECT_EQ(op.diagonal()[i], rows[i].at(static_cast<std::int64_t>(i))) << i;
  double mass = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < u.size(); ++i) {
    mass += b.points.volume[i] * lu[i];
    scale += b.points.volume[i] * std::abs(lu[i]);
  }
  EXPECT_LT(std::abs(mass), 1e-13 * scale);
  const std::vector<double> step = sample(b.points, [](const Vec3& x) { return x[0] < 0.0 ? 1.0 : 0.0; });
  op.apply(step, lu);
  for (std::size_t i = 0; i < u.size(); ++i)  // round-off of the row's sum: its diagonal's size times ε
    ASSERT_LT(std::abs(lu[i]), 1e-14 * std::abs(op.diagonal()[i])) << "the halves exchange at point " << i;
  whole.apply(step, lu);
  EXPECT_GT(*std::max_element(lu.begin(), lu.end()), 1.0) << "uncut, they do";
  // The second moments leave the cut neighbours out too.
  std::array<std::vector<double>, 6> moments, expected_moments;
  op.second_moments(kappa, {}, moments);
  for (auto& m : expected_moments) m.assign(u.size(), 0.0);
  const double h = b.points.nodes.grid.spacing;
  constexpr int kPairs[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
  for (std::size_t i = 0; i < u.size(); ++i) {
    const Coord c = b.points.nodes.coord(i);
    for (std::size_t o = 0; o < b.stencil.offsets.size(); ++o) {
      const StencilOffset& off = b.stencil.offsets[o];
      const std::int64_t j = b.points.nodes.find({c[0] + off.offset[0], c[1] + off.offset[1], c[2] + off.offset[2]});
      if (j < 0 || std::binary_search(cut.begin(), cut.end(), CutPair{static_cast<std::int32_t>(i), static_cast<std::int32_t>(j), 0}))
        continue;
      const auto bj = static_cast<std::size_t>(j);
      const double w = kappa[bj] * off.weight * b.points.volume[bj] / b.points.nodes.grid.cell_volume() * h * h;
      for (std::size_t k = 0; k < 6; ++k) expected_moments[k][i] += w * off.offset[kPairs[k][0]] * off.offset[kPairs[k][1]];
    }
  }
  for (std::size_t k = 0; k < 6; ++k)
    for (std::size_t i = 0; i < u.size(); ++i) ASSERT_NEAR(moments[k][i], expected_moments[k][i], 1e-12) << k << " " << i;
  // Refused: a pair whose offset is not its step, and an unsorted list.
  std::vector<CutPair> wrong = cut;
  wrong[0].offset = (wrong[0].offset + 1) % static_cast<std::int32_t>(b.stencil.offsets.size());
  EXPECT_THROW(StencilOperator(b.points, b.stencil, {.kappa = kappa, .allow_zero_kappa = false, .cut = wrong}), ParameterError);
  std::vector<CutPair> unsorted = cut;
  std::swap(unsorted[0], unsorted[1]);
  EXPECT_THROW(StencilOperator(b.points, b.stencil, {.kappa = kappa, .allow_zero_kappa = false, .cut = unsorted}), ParameterError);
}

TEST(StencilOperator, SecondMomentsEqualBruteForceSumsOnRandomPointSets) {
  // M_i(a) = Σ_j a_j w_o (V_j/h^d) Δx Δxᵀ over the neighbours a lookup of every offset finds
  // (κ is not read); rows a block of four leaves unwanted stay 0, wanted ones are exact.
  for (int d = 1; d <= 3; ++d) {
    const PointSet p = random_points(d, 60 + static_cast<std::uint64_t>(d));
    const Stencil stencil = quintic_stencil(d, p.nodes.grid.spacing);
    const StencilOperator op(p, stencil, random_values(p.size(), 0.5, 2.0, 5));
    const std::vector<double> a = random_values(p.size(), -1.0, 1.0, 13);
    std::vector<std::uint8_t> wanted(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) wanted[i] = i % 7 == 0 ? 1 : 0;
    std::array<std::vector<double>, 6> all, some;
    op.second_moments(a, {}, all);
    op.second_moments(a, wanted, some);
    const double h = p.nodes.grid.spacing, cell = p.nodes.grid.cell_volume();
    constexpr int kPairs[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
    double worst = 0.0, scale = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const Coord c = p.nodes.coord(i);
      double m[6] = {};
      for (const StencilOffset& o : stencil.offsets) {
        const std::int64_t j = p.nodes.find({c[0] + o.offset[0], c[1] + o.offset[1], c[2] + o.offset[2]});
        if (j < 0) continue;
        const auto uj = static_cast<std::size_t>(j);
        for (int k = 0; k < 6; ++k)
          m[k] += a[uj] * o.weight * (p.volume[uj] / cell) * h * h * o.offset[kPairs[k][0]] * o.offset[kPairs[k][1]];
      }
      for (std::size_t k = 0; k < 6; ++k) {
        scale = std::max(scale, std::abs(m[k]));
        worst = std::max(worst, std::abs(all[k][i] - m[k]));
        if (wanted[i]) {
          ASSERT_EQ(some[k][i], all[k][i]) << "a wanted row differs from the full sweep";
        }
      }
    }
    EXPECT_GT(scale, 0.1) << "d = " << d;
    EXPECT_LT(worst, 1e-14 * scale) << "d = " << d;
  }
}

TEST(StencilOperator, MatrixFreeEqualsAssembledWithVariableKappaAndReducedVolumes) {
  for (int d = 1; d <= 3; ++d) {
    Ball b = make_ball(d == 3 ? 1.0 / 20.0 : 1.0 / 64.0, d);
    reduce_volumes_near_boundary(b.points, 5);
    const std::vector<double> kappa = random_values(b.points.size(), 0.5, 2.0, 13);
    const std::vector<double> u = random_values(b.points.size(), -1.0, 1.0, 17);
    const Eigen::Map<const Eigen::VectorXd> uv(u.data(), static_cast<Eigen::Index>(u.size()));
    for (const bool variable : {false, true}) {
      const StencilOperator op(b.points, b.stencil, variable ? kappa : std::vector<double>{});
      std::vector<double> lu;
      op.apply(u, lu);
      const SparseRowMatrix a = op.assemble();
      EXPECT_LT(relative_difference(lu, a * uv), 1e-12) << "d = " << d << (variable ? ", variable kappa" : "");
      EXPECT_GT(op.interior_rows(), 0);
      EXPECT_LT(op.interior_rows(), static_cast<std::int64_t>(b.points.size()));
      SparseRowMatrix again = a;  // assembling into existing storage gives the same matrix
      op.assemble(again);
      EXPECT_EQ((again - a).norm(), 0.0);
    }
  }
}

TEST(StencilOperator, ConservesMassToRoundOffWithReducedVolumes) {
  // Σ_i V_i (L u)_i = 0 for any volumes: V_i a_ij = ψ_ij w V_i V_j / h^d is symmetric.
  for (int d = 1; d <= 3; ++d) {
    Ball b = make_ball(d == 3 ? 1.0 / 24.0 : 1.0 / 64.0, d);
    reduce_volumes_near_boundary(b.points, 23);
    const std::vector<double> u = random_values(b.points.size(), -1.0, 1.0, 29);
    const std::vector<double> kappa = random_values(b.points.size(), 0.5, 2.5, 31);
    for (const bool variable : {false, true}) {
      const StencilOperator op(b.points, b.stencil, variable ? kappa : std::vector<double>{});
      std::vector<double> lu;
      op.apply(u, lu);
      double scale = 0.0;
      for (std::size_t i = 0; i < lu.size(); ++i) scale += b.points.volume[i] * std::abs(lu[i]);
      EXPECT_LT(std::abs(op.mass_of_apply(u)), 1e-13 * scale) << "d = " << d << (variable ? ", variable kappa" : "");
      // diag(V) A is symmetric (A itself is not once volumes differ).
      const SparseRowMatrix a = op.assemble();
      const SparseRowMatrix va =
          Eigen::Map<const Eigen::VectorXd>(b.points.volume.data(), static_cast<Eigen::Index>(b.points.size())).asDiagonal() * a;
      const SparseRowMatrix vat = va.transpose();
      EXPECT_LT((va - vat).norm(), 1e-14 * va.norm()) << "d = " << d;
    }
  }
}

TEST(StencilOperator, AcceptsZeroKappaOnlyWhenAllowed) {
  // The diffuse-domain coefficient ψ = φ_i + φ_j with φ = 0 outside Ω.
  const Ball b = make_ball(1.0 / 16.0, 3);
  std::vector<double> phi(b.points.size());
  for (std::size_t i = 0; i < phi.size(); ++i) phi[i] = std::clamp((0.2 - norm(b.points.nodes.position(i))) / 0.1, 0.0, 1.0);
  EXPECT_THROW(StencilOperator(b.points, b.stencil, phi), ParameterError);
  const StencilOperator op(b.points, b.stencil, {.kappa = phi, .allow_zero_kappa = true, .cut = {}});
  const std::vector<double> u = random_values(b.points.size(), -1.0, 1.0, 37);
  std::vector<double> lu;
  op.apply(u, lu);
  const SparseRowMatrix a = op.assemble();
  EXPECT_LT(relative_difference(lu, a * Eigen::Map<const Eigen::VectorXd>(u.data(), static_cast<Eigen::Index>(u.size()))), 1e-12);
  double scale = 0.0;
  for (std::size_t i = 0; i < lu.size(); ++i) scale += b.points.volume[i] * std::abs(lu[i]);
  EXPECT_LT(std::abs(op.mass_of_apply(u)), 1e-13 * scale);
  const std::vector<double> d = op.diagonal();
  EXPECT_EQ(*std::max_element(d.begin(), d.end()), 0.0);  // rows whose neighbourhood has φ = 0
  std::vector<double> negative = phi;
  negative[3] = -0.1;
  EXPECT_THROW(StencilOperator(b.points, b.stencil, {.kappa = negative, .allow_zero_kappa = true, .cut = {}}), ParameterError);
  EXPECT_THROW(
      StencilOperator(b.points, b.stencil, {.kappa = std::vector<double>(b.points.size(), 0.0), .allow_zero_kappa = true, .cut = {}}),
      ParameterError);
}

TEST(StencilOperator, DiagonalEqualsTheAssembledDiagonal) {
  Ball b = make_ball(1.0 / 20.0, 3);
  reduce_volumes_near_boundary(b.points, 41);
  for (const bool variable : {false, true}) {
    const StencilOperator op(b.points, b.stencil, variable ? random_values(b.points.size(), 0.5, 2.0, 43) : std::vector<double>{});
    const SparseRowMatrix a = op.assemble();
    const std::vector<double> d = op.diagonal();
    ASSERT_EQ(d.size(), b.points.size());
    std::int64_t mismatches = 0;
    for (std::size_t i = 0; i < d.size(); ++i)
      mismatches += a.coeff(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(i)) == d[i] ? 0 : 1;
    EXPECT_EQ(mismatches, 0) << (variable ? "variable kappa" : "kappa = 1");
    EXPECT_LT(*std::max_element(d.begin(), d.end()), 0.0);
  }
}

TEST(StencilOperator, RowSumBoundBoundsTheSpectrum) {
  // −L is self-adjoint and positive semi-definite in the volume inner product ⟨u, v⟩_V, so power
  // iterations in the V-norm climb to its largest eigenvalue from below; Gershgorin bounds it.
  Ball b = make_ball(1.0 / 16.0, 3);
  reduce_volumes_near_boundary(b.points, 47);
  for (const bool variable : {false, true}) {
    const StencilOperator op(b.points, b.stencil, variable ? random_values(b.points.size(), 0.5, 2.0, 53) : std::vector<double>{});
    const double bound = op.row_sum_bound();
    const std::vector<double> d = op.diagonal();
    double twice_diagonal = 0.0;
    for (double x : d) twice_diagonal = std::max(twice_diagonal, 2.0 * std::abs(x));
    EXPECT_DOUBLE_EQ(bound, twice_diagonal);  // non-negative kernel: the radius equals |d_i|
    std::vector<double> v = random_values(b.points.size(), -1.0, 1.0, 59), lv;
    double estimate = 0.0;
    for (int k = 0; k < 60; ++k) {
      op.apply(v, lv);
      const double ratio = std::sqrt(volume_dot(b.points, lv, lv) / volume_dot(b.points, v, v));
      EXPECT_LE(ratio, bound * (1.0 + 1e-12)) << "iteration " << k;
      estimate = std::max(estimate, ratio);
      v = lv;
      const double scale = 1.0 / std::sqrt(volume_dot(b.points, v, v));
      for (double& x : v) x *= scale;
    }
    EXPECT_GT(estimate, 0.3 * bound) << "the bound should not be vacuous";
    RecordProperty(variable ? "power_estimate_over_bound_variable" : "power_estimate_over_bound", std::to_string(estimate / bound));
  }
}

TEST(StencilOperator, StoresAtMost100BytesPerPointOnABall) {
  // About 10^5 points, δ = 3h, quintic kernel: interior rows store no neighbour indices.
  const double h = std::cbrt(4.0 / 3.0 * 3.141592653589793 * 0.125 / 1e5);
  const Ball b = make_ball(h, 3);
  const StencilOperator op(b.points, b.stencil);
  const double n = static_cast<double>(b.points.size());
  EXPECT_GT(n, 0.9e5);
  EXPECT_LT(n, 1.1e5);
  const double bytes_per_point = static_cast<double>(op.storage_bytes()) / n;
  EXPECT_LE(bytes_per_point, 100.0);
  EXPECT_GT(static_cast<double>(op.interior_rows()), 0.6 * n);  // interior rows dominate
  RecordProperty("bytes_per_point", std::to_string(bytes_per_point));
  RecordProperty("interior_fraction", std::to_string(static_cast<double>(op.interior_rows()) / n));
  RecordProperty("csr_bytes_per_point", std::to_string((static_cast<double>(op.neighbour_count()) + n) * 16.0 / n + 8.0));
}

TEST(StencilOperator, RefusesBadVolumes) {
  Ball b = make_ball(1.0 / 16.0, 3);
  PointSet wrong = b.points;
  wrong.volume.pop_back();
  EXPECT_THROW(StencilOperator(wrong, b.stencil), ParameterError);
  wrong = b.points;
  wrong.volume[5] = 0.0;
  EXPECT_THROW(StencilOperator(wrong, b.stencil), ParameterError);
  wrong.volume[5] = -1.0;
  EXPECT_THROW(StencilOperator(wrong, b.stencil), ParameterError);
}

TEST(StencilOperator, RefusesMismatchedStencilsAndBadKappa) {
  const Ball b = make_ball(1.0 / 16.0, 3);
  const Ball other = make_ball(1.0 / 10.0, 3);
  EXPECT_THROW(StencilOperator(b.points, other.stencil), ParameterError);
  EXPECT_THROW(StencilOperator(b.points, b.stencil, std::vector<double>(b.points.size(), -1.0)), ParameterError);
  EXPECT_THROW(StencilOperator(b.points, b.stencil, std::vector<double>(3, 1.0)), ParameterError);
  UniformGrid coarse;
  coarse.dimension = 3;
  coarse.spacing = 2.0;
  coarse.origin = {-1.0, -1.0, -1.0};
  coarse.dims = {2, 2, 2};
  EXPECT_THROW(points_inside(coarse, [](const Vec3& x) { return norm(x) - 0.5; }), ParameterError);  // h larger than the part
}

TEST(StencilOperator, RowsOfEachSlabAreTheRowsOfTheWholeApplyBitForBit) {
  // An MPI rank applies its slab's rows only, from u on the slab and the planes within δ: the
  // same bits as the whole apply, for any number of slabs; entries outside the planes read are
  // never touched (NaN there stays out of the result).
  Ball b = make_ball(1.0 / 24.0, 3);
  reduce_volumes_near_boundary(b.points, 3);
  const std::vector<double> kappa = random_values(b.points.size(), 0.5, 2.0, 5), u = random_values(b.points.size(), -1.0, 1.0, 9);
  const StencilOperator op(b.points, b.stencil, kappa);
  std::vector<double> whole;
  op.apply(u, whole);
  const std::vector<std::int64_t>& nodes = b.points.nodes.nodes;
  const std::int64_t plane = static_cast<std::int64_t>(b.points.nodes.grid.dims[0]) * b.points.nodes.grid.dims[1];
  const int halo = halo_planes(b.stencil);
  std::map<std::int64_t, double> per_plane;
  for (const std::int64_t node : nodes) per_plane[node / plane] += 1.0;
  double widest = 0.0;
  for (const auto& [z, count] : per_plane) widest = std::max(widest, count);
  EXPECT_EQ(halo, 2);  // δ = 3h: offsets |o| < 3, so |o_z| ≤ 2
  for (const int ranks : {1, 2, 3, 7}) {
    const std::vector<std::size_t> starts = slab_starts(b.points, ranks);
    ASSERT_EQ(starts.size(), static_cast<std::size_t>(ranks) + 1);
    EXPECT_EQ(starts.front(), 0u);
    EXPECT_EQ(starts.back(), b.points.size());
    std::vector<double> out(b.points.size(), 0.0);
    for (int r = 0; r < ranks; ++r) {
      const std::size_t first = starts[static_cast<std::size_t>(r)], last = starts[static_cast<std::size_t>(r) + 1];
      ASSERT_LE(first, last);
      if (first > 0 && first < nodes.size()) {
        EXPECT_NE(nodes[first] / plane, nodes[first - 1] / plane) << "cut inside a z-plane";
      }
      // Balanced to within one plane of points at each of its two cuts.
      EXPECT_LE(std::abs(static_cast<double>(last - first) - static_cast<double>(nodes.size()) / ranks), widest) << ranks << " slabs";
      std::vector<double> local(u.size(), std::numeric_limits<double>::quiet_NaN());
      for (std::size_t a = 0; a < u.size() && first < last; ++a) {
        const std::int64_t z = nodes[a] / plane;
        if (z >= nodes[first] / plane - halo && z <= nodes[last - 1] / plane + halo) local[a] = u[a];
      }
      std::vector<double> rows(u.size(), 0.0);
      op.apply_rows(local, rows, first, last);
      std::copy(rows.begin() + static_cast<std::ptrdiff_t>(first), rows.begin() + static_cast<std::ptrdiff_t>(last),
                out.begin() + static_cast<std::ptrdiff_t>(first));
    }
    EXPECT_EQ(out, whole) << ranks << " slabs";
  }
  std::vector<double> rows;
  EXPECT_THROW(op.apply_rows(u, rows, 1, b.points.size()), ParameterError);  // not the first point of a grid line
  EXPECT_THROW(slab_starts(b.points, 0), ParameterError);
}

}  // namespace
}  // namespace nlgeo
