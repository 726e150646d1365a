// The matrix-free nonlocal operator on a ball's grid points: exact mass conservation, symmetry,
// sign, and exactness on quadratics (with variable κ: on ∇·(κ∇u) for linear κ) in the interior.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <random>

#include "geometry/errors.hpp"
#include "nonlocal/kernels.hpp"
#include "nonlocal/stencil_operator.hpp"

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
  const Ball b = make_ball(1.0 / 24.0, 3);
  std::vector<double> u = sample(b.points, [](const Vec3& x) { return std::sin(3.0 * x[0]) * std::cos(2.0 * x[1]) + x[2]; });
  auto run = [&](int threads) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
    const StencilOperator op(b.points, b.stencil);
    std::vector<double> lu;
    op.apply(u, lu);
    return lu;
  };
  EXPECT_EQ(run(1), run(2));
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

}  // namespace
}  // namespace nlgeo
