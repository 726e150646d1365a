// The paper's examples and the 3D studies at the coarse end of their refinement sequences (the
// full sweeps are `nlgeo verify`): observed orders and error levels with tolerances from theory.
#include <gtest/gtest.h>

#include <cmath>

#include <nlgeo/nonlocal/verification.hpp>

namespace nlgeo {
namespace {

const VerifyRecord& find(const std::vector<VerifyRecord>& records, const std::string& formulation, const std::string& reference, double eps,
                         bool moment_correction = true, const std::string& variant = "") {
  for (const VerifyRecord& r : records)
    if (r.formulation == formulation && r.reference == reference && std::abs(r.epsilon - eps) < 1e-12 * eps &&
        r.moment_correction == moment_correction && (variant.empty() || r.variant == variant))
      return r;
  throw std::runtime_error("record not found: " + formulation + " " + reference);
}

TEST(Example1, LayerErrorsAreThePapersCorrected) {
  // vc-local, constant layer on (0, ε): ‖u − u^ε‖∞ = ε/2 and ‖u − u^ε‖₁ = ε²/3 (docs/design.md section 2, item 4:
  // the paper prints ε³/3), with δ = ε/4 so the nonlocal error is well below the layer error; DDM
  // is O(ε²) in L∞, CSR O(ε).
  const auto records = verify_example1({0.1, 0.05});
  for (double eps : {0.1, 0.05}) {
    const VerifyRecord& vc = find(records, "vc-local", "u", eps);
    EXPECT_NEAR(vc.linf, eps / 2.0, 0.08 * eps / 2.0) << eps;
    EXPECT_NEAR(vc.l1, eps * eps / 3.0, 0.02 * eps * eps / 3.0) << eps;
    // the discrete solution is close to the formulation's own δ → 0 limit: the layer error dominates
    EXPECT_LT(find(records, "vc-local", "u_eps", eps).linf, 0.01 * vc.linf);
  }
  EXPECT_NEAR(find(records, "vc-local", "u", 0.05).order_l1, 2.0, 0.05);
  EXPECT_NEAR(find(records, "vc-local", "u", 0.05).order_linf, 1.0, 0.05);
  EXPECT_GT(find(records, "ddm", "u", 0.05).order_linf, 1.8);
  EXPECT_NEAR(find(records, "csr-sph", "u", 0.05).order_linf, 1.0, 0.1);
}

TEST(Example2, ConsistentLayerBeatsThePapersPointSampledLayer) {
  // Unit disc, Robin, kernel 12/π r(1 − r): the point-sampled layer of the paper against the
  // consistent layer at δ = 0.2 and 0.1 (h = δ/4).
  const auto records = verify_example2({0.2, 0.1});
  for (double delta : {0.2, 0.1}) {
    const double paper = find(records, "vc-local", "u_exact", delta, true, "paper").l2;
    const double consistent = find(records, "vc-local", "u_exact", delta, true, "consistent").l2;
    EXPECT_LT(consistent, 0.2 * paper) << delta;
    EXPECT_LT(consistent, 3e-3) << delta;
  }
}

TEST(Example3, SphConvergesAtSecondOrderWithTheMomentCorrection) {
  // Transient to steady state, quintic, δ = ε, Δx/ε = 0.25: SPH's L1 error is O(ε²) (the paper's
  // Fig. 1) with the moment correction; without it the wrong diffusion coefficient stalls it.
  const auto records = verify_example3({0.2, 0.1, 0.05, 0.025}, {0.25});
  for (double eps : {0.1, 0.05, 0.025}) EXPECT_NEAR(find(records, "sph", "u", eps, true).order_l1, 2.0, 0.1) << eps;
  EXPECT_LT(find(records, "sph", "u", 0.025, false).order_l1, 0.6);
  EXPECT_GT(find(records, "sph", "u", 0.025, false).l1, 4.0 * find(records, "sph", "u", 0.025, true).l1);
  // DDM converges too (≈ ε^1.5 here, 20x from ε = 0.2 to 0.025)
  EXPECT_LT(find(records, "ddm", "u", 0.025, true).l1, 0.05 * find(records, "ddm", "u", 0.2, true).l1);
  for (const VerifyRecord& r : records) {
    EXPECT_GT(r.steps, 0) << "the steady state is reached by time stepping";
    EXPECT_LT(std::abs(r.neumann_c), 0.05);
  }
}

TEST(ThreeD, TorusRobinWithTheDefaultFormulation) {
  // δ = ε = 3h on a torus (R = 0.6, r = 0.3), Robin α = 1: measured 1.84e-3 and 9.2e-4 at
  // h = 1/16, 1/24 (order 1.69; the plain constant layer gives 3.1e-2 at 1/24). Against the plain layer, and
  // the surface values reconstructed from the interior.
  const auto consistent = verify_3d("torus", "robin", "consistent", {1.0 / 16, 1.0 / 24});
  const auto plain = verify_3d("torus", "robin", "constant", {1.0 / 24});
  EXPECT_LT(consistent[1].l2, 1.2e-3);
  EXPECT_GT(consistent[1].order_l2, 1.5);
  EXPECT_LT(consistent[1].l2, 0.1 * plain[0].l2);
  EXPECT_LT(consistent[1].linf_boundary, 0.1 * plain[0].linf_boundary);
}

}  // namespace
}  // namespace nlgeo
