#include <algorithm>
#include <cmath>
#include <sstream>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/nonlocal/stencil.hpp>

namespace nlgeo {

Stencil build_stencil(const StencilOptions& options, const std::function<double(double)>& zeta) {
  const int d = options.dimension;
  const double h = options.spacing, delta = options.horizon;
  if (d < 1 || d > 3) throw ParameterError("stencil dimension must be 1, 2 or 3, got " + std::to_string(d));
  if (!(h > 0.0) || !std::isfinite(h)) throw ParameterError("grid spacing h must be positive, got " + std::to_string(h));
  if (!(delta > h) || !std::isfinite(delta)) {
    std::ostringstream msg;
    msg << "horizon delta = " << delta << " is not larger than the grid spacing h = " << h
        << ": every kernel vanishes at the horizon, so no point has a neighbour; use delta > h (typically 3h)";
    throw ParameterError(msg.str());
  }
  Stencil s;
  s.dimension = d;
  s.spacing = h;
  s.horizon = delta;
  const int reach = static_cast<int>(std::ceil(delta / h));
  const int rz = d >= 3 ? reach : 0, ry = d >= 2 ? reach : 0;
  const double cell = std::pow(h, d), scale = std::pow(delta, -d);
  for (int k = -rz; k <= rz; ++k)
    for (int j = -ry; j <= ry; ++j)
      for (int i = -reach; i <= reach; ++i) {
        if (i == 0 && j == 0 && k == 0) continue;
        const double r = h * std::sqrt(static_cast<double>(i * i + j * j + k * k));
        if (r > delta * (1.0 + 1e-12)) continue;  // the closed ball: δ = 3h reaches (3,0,0) and (2,2,1)
        const double w = scale * zeta(std::min(r / delta, 1.0)) / (r * r) * cell;
        if (w == 0.0) continue;  // a kernel that vanishes there contributes no neighbour
        s.offsets.push_back({{i, j, k}, w});
        s.second_moment += w * (i * h) * (i * h);
      }
  if (!(s.second_moment > 0.0))
    throw ParameterError("the kernel's discrete second moment on this stencil is not positive (" + std::to_string(s.second_moment) +
                         "); the operator would not be diffusive");
  if (options.moment_correction) {
    for (StencilOffset& o : s.offsets) o.weight /= s.second_moment;
    s.moment_corrected = true;
  }
  return s;
}

double apply_stencil(const Stencil& stencil, const std::function<double(const std::array<double, 3>&)>& u, const std::array<double, 3>& x) {
  const double ux = u(x);
  double sum = 0.0;
  for (const StencilOffset& o : stencil.offsets) {
    const std::array<double, 3> y{x[0] + o.offset[0] * stencil.spacing, x[1] + o.offset[1] * stencil.spacing,
                                  x[2] + o.offset[2] * stencil.spacing};
    sum += 2.0 * (u(y) - ux) * o.weight;
  }
  return sum;
}

}  // namespace nlgeo
