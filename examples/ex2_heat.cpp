// Example 2: steady heat conduction in a bar, set up in code, solved, and the heat through each
// boundary region.
//
//   build/examples/ex2_heat [H]      (default 0.05)
//
// The bar [0, 2] × [0, 1] × [0, 1] is heated through its end x = 0 (a flux κ ∂u/∂n = 1 into the
// bar), cooled through its end x = 2 (Robin: κ ∂u/∂n = −α (u − u∞), α = 2, u∞ = 0) and insulated on
// its sides. The exact solution is u* = 2.5 − x. The three regions come from rules on the mesh's
// face normals, as [[geometry.region]] does in a scene file; the problem is the ProblemSpec that a
// scene fills in; the stages are the ones `nlgeo solve` runs on a mesh. Prints each region's heat
// flow (into the bar: positive), the balance and the error against u*; exits with 2 if heat in
// and heat out disagree beyond the solver's tolerance.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <memory>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/surface_domain.hpp>
#include <nlgeo/nonlocal/problem.hpp>
#include <nlgeo/nonlocal/solver.hpp>

namespace {

using nlgeo::Vec3;

nlgeo::BoundaryCondition flux(double g) {
  nlgeo::BoundaryCondition bc;
  bc.kind = nlgeo::BoundaryKind::flux;
  bc.flux = [g](const Vec3&, const Vec3&, double) { return g; };
  return bc;
}

nlgeo::BoundaryCondition robin(double alpha, double ambient) {
  nlgeo::BoundaryCondition bc;
  bc.kind = nlgeo::BoundaryKind::robin;
  bc.alpha = alpha;
  bc.ambient = [ambient](const Vec3&, const Vec3&, double) { return ambient; };
  return bc;
}

}  // namespace

int main(int argc, char** argv) {
  const double h = argc > 1 ? std::atof(argv[1]) : 0.05;
  try {
    // The geometry: a box mesh with three named regions (the index is the region id).
    nlgeo::TriangleMesh bar = nlgeo::tessellate_box({0.0, 0.0, 0.0}, {2.0, 1.0, 1.0});
    bar.region_names = {"sides", "hot", "cold"};
    nlgeo::apply_region_rules(bar, {{0, [](const Vec3&, const Vec3&) { return true; }},
                                    {1, [](const Vec3&, const Vec3& n) { return n[0] < -0.9; }},
                                    {2, [](const Vec3&, const Vec3& n) { return n[0] > 0.9; }}});

    // The problem: grid spacing h, horizon δ = 3h, κ = 1, no source, one condition per region.
    nlgeo::ProblemSpec spec;
    spec.spacing = h;
    spec.horizon = 3.0 * h;
    spec.epsilon = 3.0 * h;
    spec.boundary = {flux(0.0), flux(1.0), robin(2.0, 0.0)};

    // The signed distance in a band as deep as the problem reads it (plus two cells), with the
    // face lists that give each face its own share of the boundary layer near edges and corners.
    const nlgeo::SurfaceDomainOptions options{.band = {.voxel = h, .half_width = nlgeo::band_reach(spec).depth + 2.0 * h}};
    const std::unique_ptr<nlgeo::SurfaceDomain> surface = nlgeo::prepare_surface_domain(bar, options, /*faces=*/true);
    nlgeo::Domain domain;
    domain.field = &surface->field();
    domain.bounds = surface->band_field().aligned_bounds(nlgeo::bounding_box(bar));

    const nlgeo::System system = nlgeo::build_system(domain, spec);
    const nlgeo::Solution solution = nlgeo::solve_steady(system);
    const nlgeo::Diagnostics d = nlgeo::diagnose(system, solution.u, 0.0, solution.report.neumann_c);

    std::printf("%zu points, %d %s iterations\n", system.size(), solution.report.iterations, solution.report.method.c_str());
    for (std::size_t r = 0; r < bar.region_names.size(); ++r)
      std::printf("heat into the bar through %-5s %+.6f\n", bar.region_names[r].c_str(), d.region_flux[r]);
    std::printf("balance (sum of the above)     %+.3e  (relative to the gross exchange %.3e)\n", d.balance, d.gross);
    const nlgeo::ErrorNorms e = nlgeo::error_norms(system, solution.u, [](const Vec3& x) { return 2.5 - x[0]; });
    std::printf("error against u* = 2.5 - x: L2 %.3e (relative %.3e), max %.3e\n", e.l2, e.l2_relative, e.linf);
    // Heat in = heat out is exact for the discrete system, to the solver's tolerance.
    return std::abs(d.balance) <= 1e-8 * d.gross ? 0 : 2;
  } catch (const std::exception& e) {  // nlgeo's errors name the problem and the fix
    std::fprintf(stderr, "ex2_heat: %s\n", e.what());
    return 1;
  }
}
