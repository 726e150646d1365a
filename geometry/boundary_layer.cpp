#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include <nlgeo/geometry/boundary_layer.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/named_enum.hpp>

namespace nlgeo {
namespace {

void require_epsilon(double epsilon) {
  if (!(epsilon > 0.0) || !std::isfinite(epsilon)) {
    std::ostringstream msg;
    msg << "boundary-layer width epsilon must be a positive number, got " << epsilon << "; e.g. 3 voxels";
    throw ParameterError(msg.str());
  }
}

/// Indicator of (0, σ) with the mean of the one-sided limits at the jumps: a node exactly on Γ
/// (CAD faces on grid planes) or at depth σ counts half, as the trapezoid rule would.
double step_kernel(double r, double sigma) {
  if (r > 0.0 && r < sigma) return 1.0;
  return (r == 0.0 || r == sigma) ? 0.5 : 0.0;
}

}  // namespace

LayerKernel parse_layer_kernel(const std::string& name) {
  return parse_named_enum<LayerKernel>(name, kLayerKernels, "boundary-layer kernel");
}

PhaseField parse_phase_field(const std::string& name) { return parse_named_enum<PhaseField>(name, kPhaseFields, "phase field"); }

double layer_support(const BoundaryLayerOptions& options) {
  switch (options.kernel) {
    case LayerKernel::constant:
      return options.sigma;
    case LayerKernel::smooth:
      return 1.0;
    case LayerKernel::linear:
      return 1.0;
    case LayerKernel::ddm_clamp:
      return 1.0;
    case LayerKernel::ddm_tanh:
      return 3.0;
  }
  return 1.0;
}

double boundary_layer(const BoundaryLayerOptions& options, double s) {
  require_epsilon(options.epsilon);
  const double eps = options.epsilon;
  const double r = -s / eps;  // depth inside Ω in units of ε
  switch (options.kernel) {
    case LayerKernel::constant:
      if (!(options.sigma > 0.0)) throw ParameterError("constant layer support sigma must be positive");
      return step_kernel(r, options.sigma) / (options.sigma * eps);
    case LayerKernel::smooth:
      return (r > 0.0 && r < 1.0) ? (1.0 - std::cos(2.0 * std::numbers::pi * r)) / eps : 0.0;
    case LayerKernel::linear:
      return (r >= 0.0 && r < 1.0) ? 2.0 * (1.0 - r) / eps * (r == 0.0 ? 0.5 : 1.0) : 0.0;
    case LayerKernel::ddm_clamp:
      return step_kernel(r, 1.0) / eps;
    case LayerKernel::ddm_tanh: {
      if (std::abs(r) >= 3.0) return 0.0;
      const double c = std::cosh(3.0 * s / eps);
      return 1.5 / (eps * c * c);
    }
  }
  return 0.0;
}

double phase_field(PhaseField phase, double epsilon, double s) {
  require_epsilon(epsilon);
  if (phase == PhaseField::clamp) return std::clamp(-s / epsilon, 0.0, 1.0);
  return 0.5 * (1.0 - std::tanh(3.0 * s / epsilon));
}

AreaIdentity area_identity(const std::vector<double>& s, double cell_volume, const BoundaryLayerOptions& options, double exact_area,
                           const std::vector<double>& jacobian) {
  if (!jacobian.empty() && jacobian.size() != s.size())
    throw ParameterError("area identity: " + std::to_string(jacobian.size()) + " Jacobians for " + std::to_string(s.size()) + " nodes");
  AreaIdentity result;
  result.exact_area = exact_area;
  result.corrected = !jacobian.empty();
  double sum = 0.0, corrected = 0.0;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double z = boundary_layer(options, s[i]);
    if (z == 0.0) continue;
    ++result.layer_nodes;
    sum += z;
    if (result.corrected) corrected += z / jacobian[i];
  }
  result.layer_sum = sum * cell_volume;
  result.relative_error = exact_area > 0.0 ? (result.layer_sum - exact_area) / exact_area : 0.0;
  if (result.corrected) {
    result.layer_sum_corrected = corrected * cell_volume;
    result.relative_error_corrected = exact_area > 0.0 ? (result.layer_sum_corrected - exact_area) / exact_area : 0.0;
  }
  return result;
}

}  // namespace nlgeo
