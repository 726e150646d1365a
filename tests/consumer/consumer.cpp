// Uses both installed libraries the way another program would, and checks two exact results:
// the distance to a tessellated ball against the ball's, within the tessellation's sagitta, and
// the moment-corrected stencil on a quadratic, whose nonlocal Laplacian is exact (Δu = 6).
#include <cmath>
#include <cstdio>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/nonlocal/kernels.hpp>
#include <nlgeo/nonlocal/stencil.hpp>

int main() {
  const nlgeo::TriangleMesh ball = nlgeo::tessellate_ball({0.0, 0.0, 0.0}, 1.0, 4);
  const nlgeo::ExactDistance distance(ball);
  double worst = 0.0;
  for (double r : {0.3, 0.8, 1.2, 1.7}) {
    const nlgeo::SurfacePoint q = distance.query({r * 0.48, r * 0.6, r * 0.64});
    worst = std::max(worst, std::abs(q.s - (r - 1.0)));
  }
  nlgeo::StencilOptions options;
  options.spacing = 0.05;
  options.horizon = 0.15;
  const nlgeo::Kernel kernel(nlgeo::KernelKind::constant, 3);
  const nlgeo::Stencil stencil = nlgeo::build_stencil(options, [&](double r) { return kernel.value(r); });
  const double laplacian = nlgeo::apply_stencil(
      stencil, [](const std::array<double, 3>& x) { return x[0] * x[0] + x[1] * x[1] + x[2] * x[2]; }, {0.1, 0.2, 0.3});
  std::printf("distance error %.3g (bound 0.01), nonlocal Laplacian of |x|^2: %.15g (exact 6)\n", worst, laplacian);
  return worst < 1e-2 && std::abs(laplacian - 6.0) < 1e-9 ? 0 : 1;
}
