// The distributed build (SystemBuilder with ranks, docs/design.md section 10) against the serial
// one, with P threads of one process as the ranks: each rank's owned rows must be the serial
// system's rows bit for bit (points, s, layer, tangential scale, operator rows), the halo must
// hold its owners' values, and the whole-system sums must agree to round-off. No MPI needed.
#include <gtest/gtest.h>

#include <barrier>
#include <cmath>
#include <mutex>
#include <random>
#include <thread>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/distributed.hpp>
#include <nlgeo/nonlocal/solver.hpp>

namespace nlgeo {
namespace {

/// P threads as the ranks of a run: every collective call meets at a barrier.
struct Meeting {
  explicit Meeting(int ranks) : size(ranks), sync(ranks), slots(static_cast<std::size_t>(ranks)) {}
  int size;
  std::barrier<> sync;
  std::vector<std::vector<double>> slots;
  std::vector<double> global;
  std::string text;
};

class ThreadRank final : public Collective {
 public:
  ThreadRank(Meeting& meeting, int rank) : m_(meeting), rank_(rank) {}
  int rank() const override { return rank_; }
  int size() const override { return m_.size; }
  void sum(std::span<double> values) const override { reduce(values, false); }
  void max(std::span<double> values) const override { reduce(values, true); }
  void exchange(const PointPart& part, std::span<double> values) const override {
    if (rank_ == 0) m_.global.assign(static_cast<std::size_t>(part.global_count), std::nan(""));
    m_.sync.arrive_and_wait();
    for (std::size_t a = part.owned_begin; a < part.owned_end; ++a) m_.global[static_cast<std::size_t>(part.global_first) + a] = values[a];
    m_.sync.arrive_and_wait();
    for (std::size_t a = 0; a < values.size(); ++a) values[a] = m_.global[static_cast<std::size_t>(part.global_first) + a];
    m_.sync.arrive_and_wait();
  }
  std::string broadcast(const std::string& text) const override {
    if (rank_ == 0) m_.text = text;
    m_.sync.arrive_and_wait();
    std::string out = m_.text;
    m_.sync.arrive_and_wait();
    return out;
  }
  void barrier() const override { m_.sync.arrive_and_wait(); }

 private:
  void reduce(std::span<double> values, bool maximum) const {
    m_.slots[static_cast<std::size_t>(rank_)].assign(values.begin(), values.end());
    m_.sync.arrive_and_wait();
    std::vector<double> out = m_.slots[0];
    for (std::size_t r = 1; r < m_.slots.size(); ++r)
      for (std::size_t k = 0; k < out.size(); ++k) out[k] = maximum ? std::max(out[k], m_.slots[r][k]) : out[k] + m_.slots[r][k];
    m_.sync.arrive_and_wait();
    std::copy(out.begin(), out.end(), values.begin());
  }
  Meeting& m_;
  int rank_;
};

/// The system of every rank, built by P threads at once (the systems' collective calls meet in
/// `meeting`, which must outlive them).
std::vector<System> build_on_ranks(const Domain& domain, const ProblemSpec& spec, Meeting& meeting) {
  const int ranks = meeting.size;
  std::vector<System> out(static_cast<std::size_t>(ranks));
  std::vector<std::string> errors(static_cast<std::size_t>(ranks));
  std::vector<std::thread> threads;
  for (int r = 0; r < ranks; ++r)
    threads.emplace_back([&, r] {
      try {
        out[static_cast<std::size_t>(r)] = build_system(domain, spec, {}, std::make_shared<ThreadRank>(meeting, r));
      } catch (const std::exception& e) {
        errors[static_cast<std::size_t>(r)] = e.what();
      }
    });
  for (std::thread& t : threads) t.join();
  for (const std::string& e : errors) EXPECT_EQ(e, "");
  return out;
}

BoundaryCondition robin() {
  BoundaryCondition bc;
  bc.kind = BoundaryKind::robin;
  bc.alpha = 1.0;
  bc.ambient = [](const Vec3& p, const Vec3&, double) { return p[0] + p[1] * p[2]; };
  return bc;
}

ProblemSpec spec_at(double h, Formulation formulation) {
  ProblemSpec spec;
  spec.formulation = formulation;
  spec.spacing = h;
  spec.horizon = 3.0 * h;
  spec.boundary = {robin()};
  spec.source = [](const Vec3& x, double) { return std::sin(2.0 * x[0]) + x[2]; };
  spec.kappa = [](const Vec3& x) { return 1.0 + 0.3 * (x[2] > 0.1 ? 1.0 : 0.0); };
  return spec;
}

/// Every rank's owned and halo rows against the serial system's.
void expect_parts_match_the_whole(const System& whole, const std::vector<System>& parts) {
  std::size_t owned = 0;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::vector<double> u_whole(whole.size());
  for (double& x : u_whole) x = uniform(rng);
  std::vector<double> lu_whole;
  whole.op->apply(u_whole, lu_whole);
  for (const System& part : parts) {
    ASSERT_TRUE(part.part.distributed());
    EXPECT_EQ(part.part.global_count, static_cast<std::int64_t>(whole.size()));
    EXPECT_EQ(part.fixed_count, whole.fixed_count);
    EXPECT_EQ(part.max_depth, whole.max_depth);
    EXPECT_EQ(part.tangential_passes, whole.tangential_passes);
    EXPECT_EQ(part.has_robin, whole.has_robin);
    EXPECT_EQ(part.pure_neumann, whole.pure_neumann);
    EXPECT_NEAR(part.layer_sum, whole.layer_sum, 1e-12 * whole.layer_sum);
    EXPECT_LT(part.size(), whole.size());  // a slab and its halo, not the whole system
    owned += part.part.owned_end - part.part.owned_begin;
    std::vector<double> u(part.size());
    for (std::size_t a = 0; a < part.size(); ++a) {
      const auto g = static_cast<std::size_t>(part.part.global_first) + a;
      ASSERT_EQ(part.points.nodes.nodes[a], whole.points.nodes.nodes[g]);
      EXPECT_EQ(part.s[a], whole.s[g]);
      EXPECT_EQ(part.points.volume[a], whole.points.volume[g]);
      EXPECT_EQ(part.layer_scale[a], whole.layer_scale[g]) << "point " << g;  // exchanged every pass: halo too
      EXPECT_EQ(part.layer[a], whole.layer[g]) << "point " << g;              // exchanged: halo too
      u[a] = u_whole[g];
    }
    std::vector<double> lu;
    part.op->apply(u, lu);
    for (std::size_t a = part.part.owned_begin; a < part.part.owned_end; ++a) {
      const auto g = static_cast<std::size_t>(part.part.global_first) + a;
      EXPECT_EQ(part.op->diagonal()[a], whole.op->diagonal()[g]) << "row " << g;
      EXPECT_EQ(lu[a], lu_whole[g]) << "row " << g;
    }
  }
  EXPECT_EQ(owned, whole.size());  // the slabs cover every point once
}

TEST(DistributedBuild, BallRowsAreTheSerialRowsBitForBitOnTwoAndThreeRanks) {
  const auto ball = make_ball({0.0, 0.0, 0.0}, 0.5);
  const Domain domain = analytic_domain(*ball);
  const ProblemSpec spec = spec_at(1.0 / 24, Formulation::vc_local);
  const System whole = build_system(domain, spec);
  ASSERT_GT(whole.tangential_passes, 1);  // the passes exchange c: more than one is the test
  for (const int ranks : {2, 3}) {
    SCOPED_TRACE(std::to_string(ranks) + " ranks");
    Meeting meeting(ranks);
    expect_parts_match_the_whole(whole, build_on_ranks(domain, spec, meeting));
  }
}

TEST(DistributedBuild, BoxFacesEdgesAndNonlocalAveragesMatchTheSerialBuild) {
  // The box's faces give face terms, edges and corners; vc-nonlocal's averages read μ = δ.
  const auto box = make_box({-0.5, -0.4, -0.45}, {0.5, 0.4, 0.45});
  const Domain domain = analytic_domain(*box);
  for (const Formulation f : {Formulation::vc_local, Formulation::vc_nonlocal}) {
    SCOPED_TRACE(to_string(f));
    const ProblemSpec spec = spec_at(1.0 / 20, f);
    const System whole = build_system(domain, spec);
    Meeting meeting(3);
    const std::vector<System> parts = build_on_ranks(domain, spec, meeting);
    expect_parts_match_the_whole(whole, parts);
    std::size_t face_terms = 0;
    for (const System& p : parts)
      for (const FaceTerm& t : p.face_terms) face_terms += t.point >= p.part.owned_begin && t.point < p.part.owned_end ? 1 : 0;
    EXPECT_EQ(face_terms, whole.face_terms.size());
  }
}

TEST(DistributedBuild, DiagnosticsAndErrorsOfThePartsSumToTheWholeSystems) {
  const auto ball = make_ball({0.0, 0.0, 0.0}, 0.5);
  const Domain domain = analytic_domain(*ball);
  const ProblemSpec spec = spec_at(1.0 / 24, Formulation::vc_local);
  const System whole = build_system(domain, spec);
  auto field = [](const Vec3& x) { return std::cos(x[0]) + x[1] * x[2]; };
  std::vector<double> u_whole(whole.size());
  for (std::size_t a = 0; a < whole.size(); ++a) u_whole[a] = field(whole.points.nodes.position(a)) + 1e-3;
  const Diagnostics d_whole = diagnose(whole, u_whole, 0.0, 0.0);
  const ErrorNorms e_whole = error_norms(whole, u_whole, field);
  Meeting meeting(3);
  const std::vector<System> parts = build_on_ranks(domain, spec, meeting);
  // The reductions are collective: every rank calls them together.
  std::vector<Diagnostics> d(parts.size());
  std::vector<ErrorNorms> e(parts.size());
  std::vector<std::thread> threads;
  for (std::size_t r = 0; r < parts.size(); ++r)
    threads.emplace_back([&, r] {
      std::vector<double> u(parts[r].size());
      for (std::size_t a = 0; a < u.size(); ++a) u[a] = field(parts[r].points.nodes.position(a)) + 1e-3;
      d[r] = diagnose(parts[r], u, 0.0, 0.0);
      e[r] = error_norms(parts[r], u, field);
    });
  for (std::thread& t : threads) t.join();
  for (std::size_t r = 0; r < parts.size(); ++r) {
    EXPECT_NEAR(d[r].mass, d_whole.mass, 1e-12 * std::abs(d_whole.mass));
    EXPECT_NEAR(d[r].source_total, d_whole.source_total, 1e-12);
    ASSERT_EQ(d[r].region_flux.size(), d_whole.region_flux.size());
    EXPECT_NEAR(d[r].region_flux[0], d_whole.region_flux[0], 1e-12 * std::abs(d_whole.region_flux[0]));
    EXPECT_NEAR(e[r].l2, e_whole.l2, 1e-12 * e_whole.l2);
    EXPECT_EQ(e[r].linf, e_whole.linf);
    EXPECT_EQ(e[r].points, e_whole.points);
  }
}

TEST(DistributedBuild, PlaneCutsBalanceThePointsAndRefuseMoreRanksThanPlanes) {
  const std::vector<double> per_plane{0, 0, 5, 10, 10, 10, 5, 0};
  EXPECT_EQ(plane_cuts(per_plane, 1), (std::vector<int>{0, 8}));
  EXPECT_EQ(plane_cuts(per_plane, 2), (std::vector<int>{0, 5, 8}));  // 25 | 15, the cut at 20 ± 5 (a tie: the later plane)
  const std::vector<int> five = plane_cuts(per_plane, 5);
  ASSERT_EQ(five.size(), 6u);
  for (std::size_t r = 0; r + 1 < five.size(); ++r) {
    double points = 0.0;
    for (int k = five[r]; k < five[r + 1]; ++k) points += per_plane[static_cast<std::size_t>(k)];
    EXPECT_GT(points, 0.0) << "slab " << r << " is empty";
  }
  EXPECT_THROW(plane_cuts(per_plane, 6), ParameterError);  // five planes hold points
  EXPECT_THROW(plane_cuts(per_plane, 0), ParameterError);
}

}  // namespace
}  // namespace nlgeo
