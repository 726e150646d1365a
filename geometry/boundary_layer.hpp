// Boundary layer ζ^b_ε(d_Γ(x)) and diffuse-domain phase fields φ_ε built from a signed distance.
//
// Paper section 3.3: ζ^b is a kernel on (0, σ) with ∫_0^σ ζ^b = 1 and ζ^b_ε(r) = ε⁻¹ ζ^b(r/ε), so
// that ∫_Ω ζ^b_ε(d_Γ) g̃ v dx → ∫_Γ g v (eq. 12d). DDM (eq. 20b) uses ζ^b_ε = |∇φ_ε|.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace nlgeo {

/// Boundary-layer kernels.
enum class LayerKernel {
  /// ζ^b = 1/σ on (0, σ) (Example 1 uses σ = 1/2, i.e. ζ^b = 2).
  constant,
  /// ζ^b = 1 − cos(2π r) = 2 sin²(π r) on (0, 1): smooth, compactly supported, zero with zero
  /// slope at both ends (on Γ too), so grid sums of it converge fast; ∫ = 1, mean depth 1/2.
  smooth,
  /// ζ^b = 2(1 − r) on (0, 1): Example 2's layer (2/ε²)(ε − d)₊, largest on Γ.
  linear,
  /// |∇φ_ε| of φ_ε = clamp(−s/ε, 0, 1): 1/ε on (0, ε) inside Ω (equals `constant` with σ = 1).
  ddm_clamp,
  /// |∇φ_ε| of φ_ε = ½(1 − tanh(3s/ε)): (3/2ε) sech²(3s/ε), on both sides of Γ.
  ddm_tanh,
};
/// Every LayerKernel, in the order their names are listed: the one list every reader accepts.
inline constexpr std::array kLayerKernels{LayerKernel::constant, LayerKernel::smooth, LayerKernel::linear, LayerKernel::ddm_clamp,
                                          LayerKernel::ddm_tanh};

/// Phase fields φ_ε (smoothed indicators of Ω).
enum class PhaseField {
  /// clamp(−s/ε, 0, 1): 0 outside, 1 deeper than ε inside.
  clamp,
  /// ½(1 − tanh(3s/ε)).
  tanh,
};
/// Every PhaseField, in the order their names are listed.
inline constexpr std::array kPhaseFields{PhaseField::clamp, PhaseField::tanh};

/// Parses "constant" | "smooth" | "linear" | "ddm-clamp" | "ddm-tanh". @throw ParameterError otherwise.
LayerKernel parse_layer_kernel(const std::string& name);
/// The name parse_layer_kernel() reads for `kernel` ("constant", "smooth", "linear", "ddm-clamp", "ddm-tanh").
inline std::string to_string(LayerKernel kernel) {
  switch (kernel) {
    case LayerKernel::constant:
      return "constant";
    case LayerKernel::smooth:
      return "smooth";
    case LayerKernel::linear:
      return "linear";
    case LayerKernel::ddm_clamp:
      return "ddm-clamp";
    case LayerKernel::ddm_tanh:
      return "ddm-tanh";
  }
  return "?";
}
/// Parses "clamp" | "tanh". @throw ParameterError otherwise.
PhaseField parse_phase_field(const std::string& name);
/// The name parse_phase_field() reads for `phase`: "clamp" or "tanh".
inline std::string to_string(PhaseField phase) { return phase == PhaseField::clamp ? "clamp" : "tanh"; }

/// Layer parameters.
struct BoundaryLayerOptions {
  /// Shape ζ^b of the layer (and, for the ddm_* kernels, the phase field it is the gradient of).
  LayerKernel kernel = LayerKernel::constant;
  /// Layer width ε, world units (> 0).
  double epsilon = 0.0;
  /// Support σ of the constant kernel, in units of ε (ignored by the others).
  double sigma = 1.0;
};

/// Distance from Γ, in units of ε, beyond which the layer is zero (for ddm_tanh: below 3e-8 of
/// its peak, |s| < 3ε, so the truncated mass is tanh(9) = 1 − 3·10⁻⁸).
double layer_support(const BoundaryLayerOptions& options);

/// ζ^b_ε at a node with signed distance s (world units, negative inside). One-sided kernels are
/// zero outside Ω (s > 0); at their jumps (s = 0 and s = −σε) the step kernels take half their
/// value, so nodes lying exactly on Γ are weighted as by the trapezoid rule.
/// @throw ParameterError when ε ≤ 0.
double boundary_layer(const BoundaryLayerOptions& options, double s);

/// φ_ε at signed distance s. @throw ParameterError when ε ≤ 0.
double phase_field(PhaseField phase, double epsilon, double s);

/// The discrete surface-area identity Σ_i ζ^b_ε(s_i) V_i ≈ |Γ|, plain and with the curvature
/// Jacobian correction Σ_i ζ^b_ε(s_i) V_i / |J_i| (section 3.3, last paragraph).
struct AreaIdentity {
  /// The reference area |Γ| passed in, world units².
  double exact_area = 0.0;
  /// Σ_i ζ^b_ε(s_i) V_i, world units².
  double layer_sum = 0.0;
  /// (layer_sum − exact_area) / exact_area (signed; 0 when exact_area ≤ 0).
  double relative_error = 0.0;
  /// Whether Jacobians were given; the two `_corrected` members are set only then (0 otherwise).
  bool corrected = false;
  /// Σ_i ζ^b_ε(s_i) V_i / |J_i|, world units².
  double layer_sum_corrected = 0.0;
  /// (layer_sum_corrected − exact_area) / exact_area (signed; 0 when exact_area ≤ 0).
  double relative_error_corrected = 0.0;
  /// Nodes with a non-zero layer value.
  std::int64_t layer_nodes = 0;
};

/// Evaluates the identity over nodes with signed distances `s` and cell volume `cell_volume`.
/// Sums run in node order (deterministic).
/// @param s signed distance of each node, world units, negative inside Ω.
/// @param cell_volume volume V_i of the cell of every node (h³ on a uniform grid), world units³.
/// @param options the layer ζ^b_ε whose sum is taken (kernel, ε, σ).
/// @param exact_area the reference area |Γ| (usually the mesh's area), world units²; ≤ 0 leaves the relative errors at 0.
/// @param jacobian per-node |J| = 1 + 2 H s + K s² at the closest point, or empty for none.
/// @return the sums, their relative errors and the number of nodes in the layer.
/// @throw ParameterError when `jacobian` is neither empty nor as long as `s`, or (for a non-empty `s`) when ε ≤ 0 or the
///        constant kernel's σ ≤ 0.
AreaIdentity area_identity(const std::vector<double>& s, double cell_volume, const BoundaryLayerOptions& options, double exact_area,
                           const std::vector<double>& jacobian = {});

}  // namespace nlgeo
