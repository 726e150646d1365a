// The cases the preconditioner suites (test_multigrid, test_amg) share: the analytic ball with the
// manufactured solution and Robin, pure Neumann or fixed-value data at a given h and δ/h, solved
// with one preconditioner.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/nonlocal/problem.hpp>
#include <nlgeo/nonlocal/solver.hpp>
#include <nlgeo/nonlocal/verification.hpp>

namespace nlgeo_test {

inline const nlgeo::AnalyticShape& ball() {
  static const auto shape = nlgeo::make_ball({0, 0, 0}, 0.5);
  return *shape;
}

enum class Data { robin, neumann, value };

/// The manufactured problem on the ball with `data` on Γ, δ = ε = ratio × h.
inline nlgeo::ProblemSpec spec_for(Data data, double h, double ratio = 3.0) {
  using namespace nlgeo;
  ProblemSpec spec = manufactured_robin_spec(h);
  spec.horizon = spec.epsilon = ratio * h;
  BoundaryCondition bc;
  if (data == Data::neumann) {
    bc.kind = BoundaryKind::flux;
    bc.flux = [](const Vec3& p, const Vec3& n, double) { return dot(manufactured_gradient(p), n); };
    spec.boundary = {bc};
  } else if (data == Data::value) {
    bc.kind = BoundaryKind::value;
    bc.value = [](const Vec3& x, const Vec3&, double) { return manufactured_u(x); };
    spec.boundary = {bc};
  }
  return spec;
}

inline nlgeo::Solution solve_with(const nlgeo::System& sys, nlgeo::PreconditionerChoice choice) {
  nlgeo::SolverOptions o;
  o.preconditioner = choice;
  return nlgeo::solve_steady(sys, o);
}

inline double max_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double worst = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  return worst;
}

}  // namespace nlgeo_test
