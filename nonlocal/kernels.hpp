// Interaction kernels ζ of the nonlocal operator and the SPH kernels W they may come from.
//
// Paper eq. (1): ζ is radial, supported on the unit ball (r < 1) and normalised so that
// ∫_{B_1 ⊂ R^d} ζ(|x|) dx = d; the scaled kernel is ζ_δ(r) = δ^−d ζ(r/δ) (eq. 7c). With that
// normalisation L_δ u(x) = ∫ (u(y) − u(x)) / |y − x|² · 2 ζ_δ(|y − x|) dy tends to Δu (eq. 2).
// An SPH kernel W with ∫_{R^d} W = 1 (eq. 7a) gives ζ(r) = −r W′(r) (eq. 7b), which integrates
// to d by parts when W vanishes continuously at r = 1.
//
// Every kernel here is normalised exactly for the dimension in use (docs/design.md section 2, item 2
// and 5: the paper's Example 3 prints a 3D constant for a 1D problem, and Example 2's 6/π
// normalises to 1 rather than d in 2D).
//
// Radii r passed to the unscaled functions are in units of the horizon δ (the unit ball); the
// scaled functions take world-unit distances and δ in world units.
#pragma once

#include <string>
#include <vector>

namespace nlgeo {

/// Volume of the unit ball in R^d (d = 1, 2, 3): 2, π, 4π/3. @throw ParameterError otherwise.
double unit_ball_volume(int dimension);

/// Surface measure of the unit sphere S^{d−1}: 2, 2π, 4π. @throw ParameterError otherwise.
double unit_sphere_area(int dimension);

/// The constant kernel ζ(r) = d / |B_1| on 0 ≤ r < 1 and 0 elsewhere, normalised for the
/// dimension in use (eq. 1). Same values as `Kernel(KernelKind::constant, dimension).value(r)`
/// on r ≥ 0. @throw ParameterError when the dimension is not 1, 2 or 3.
double constant_kernel(int dimension, double r);

/// The kernel families. Each is normalised for d = 1, 2, 3 from its exact integral; c_d below
/// is `Kernel::normalisation()`, |S| = |S^{d−1}|, |B| = |B_1|.
enum class KernelKind {
  /// ζ = c_d on r < 1, c_d = d / |B| (eq. 1): 1/2, 2/π, 9/(4π). Not from a bounded W
  /// (−rW′ = c_d gives W = −c_d ln r).
  constant,
  /// ζ = c_d r(1 − r), Example 2's kernel normalised to eq. (1): c_d = d(d + 1)(d + 2)/|S| =
  /// 3, 12/π, 15/π (the paper's 6/π is half of the 2D value, docs/design.md section 2, item 5). It comes from
  /// the SPH kernel W = (c_d/2)(1 − r)², which has ∫W = 1 (eq. 7a) with the same c_d.
  linear,
  /// SPH kernel W = c_d (exp(−r²/σ²) − exp(−1/σ²)) on r < 1: a Gaussian of width σ cut at
  /// r = 1 and shifted to vanish there, ζ = −rW′ = c_d (2r²/σ²) exp(−r²/σ²) (eq. 7b);
  /// 1/c_d = |S| σ^d γ(d/2, 1/σ²)/2 − |B| exp(−1/σ²) with γ the lower incomplete gamma function
  /// (γ(1/2, x) = √π erf(√x), γ(1, x) = 1 − e^{−x}, γ(3/2, x) = (√π/2) erf(√x) − √x e^{−x}).
  /// The shift matters: a plain cut leaves W(1⁻) ≠ 0 and −rW′ then misses |S| W(1⁻) of the mass d.
  gaussian,
  /// Example 3's quintic spline (support 3h, from [1]) written on the unit ball, q = 3r = r/h with
  /// δ = 3h: W = c_d [(3 − q)⁵₊ − 6(2 − q)⁵₊ + 15(1 − q)⁵₊], c_d = 3^d × (the constant for h = 1)
  /// = 3/120, 9·7/(478π), 27/(120π) = 1/40, 63/(478π), 9/(40π); ζ = −rW′ (eq. 7b). Breakpoints at
  /// r = 1/3 and 2/3. The paper's 81/(359π) is ≈ the 3D value, not the 1D one (docs/design.md section 2, item 2).
  quintic,
  /// ζ = c_d (1 − α r²) on r < 1 (section 2.3 and ref [14], Mengesha–Du): positive near the
  /// origin and negative on 1/√α < r < 1 when α > 1; c_d = d²(d + 2) / (|S| (d + 2 − dα)), so
  /// α < (d + 2)/d keeps the mass positive. The operator stays positive: its Fourier symbol
  /// (`fourier_symbol`) is ≈ k²/2 · second_moment = k²/2 for small k, tends to ∫ζ/|z|² > 0
  /// (+∞ for d = 1, 2; |S| c_d (1 − α/3) for d = 3) for large k, and is positive in between
  /// (checked by the tests for several α); a positive symbol makes −L_δ positive semi-definite,
  /// which is what a sign-changing kernel needs for a well-posed model (the setting of [14]).
  /// Not from a bounded W (W = −c_d ln r + c_d α (r² − 1)/2).
  sign_changing,
};

/// Parses "constant" | "linear" | "gaussian" | "quintic" | "sign-changing".
/// @throw ParameterError naming the valid names otherwise.
KernelKind parse_kernel_kind(const std::string& name);

/// The name `parse_kernel_kind` accepts for `kind`.
std::string to_string(KernelKind kind);

/// Shape parameters of the families that have one (dimensionless, units of δ).
struct KernelOptions {
  /// σ of the Gaussian, units of δ (0.1 ≤ σ ≤ 2). The default cuts at 3σ, where exp(−9) ≈ 1.2e-4.
  double gaussian_width = 1.0 / 3.0;
  /// α of the sign-changing kernel, 1 < α < (d + 2)/d (so below 5/3 for every d). The default
  /// 5/4 changes sign at r = 2/√5 ≈ 0.894.
  double sign_change_alpha = 1.25;
};

/// A normalised interaction kernel ζ (eq. 1, 7) for one dimension: a plain value type, cheap to
/// copy; evaluation has no side effects.
class Kernel {
 public:
  /// Builds and normalises the kernel for `dimension` (1, 2 or 3).
  /// @throw ParameterError for another dimension or options out of range.
  Kernel(KernelKind kind, int dimension, const KernelOptions& options = {});

  /// The family.
  KernelKind kind() const { return kind_; }
  /// The dimension d the kernel is normalised for.
  int dimension() const { return dimension_; }
  /// The shape parameters in use.
  const KernelOptions& options() const { return options_; }
  /// The constant c_d of the family (see KernelKind): the factor in front of W for the SPH-derived
  /// kinds (gaussian, quintic, linear's W/2 and ζ share it), of ζ for the others.
  double normalisation() const { return normalisation_; }

  /// ζ(r) on the unit ball (eq. 1): r ≥ 0 in units of δ, 0 for r ≥ 1.
  /// @throw ParameterError when r is negative or not a number.
  double value(double r) const;

  /// ζ_δ(r) = δ^−d ζ(r/δ) (eq. 7c): r ≥ 0 and δ > 0 in world units, zero for r ≥ δ.
  /// @throw ParameterError when r < 0 or δ ≤ 0 (or either is not a number).
  double scaled_value(double r, double delta) const;

  /// Whether the kernel comes from a bounded SPH kernel W (eq. 7): gaussian, quintic, linear.
  bool has_sph() const;

  /// W(r) with ∫_{R^d} W = 1 (eq. 7a): r ≥ 0 in units of δ, 0 for r ≥ 1.
  /// @throw ParameterError when !has_sph() or r is negative or not a number.
  double sph(double r) const;

  /// W′(r) = dW/dr, so that ζ(r) = −r W′(r) (eq. 7b); one-sided (from r > 0) at r = 0, 0 for r ≥ 1.
  /// @throw ParameterError when !has_sph() or r is negative or not a number.
  double sph_derivative(double r) const;

  /// W^δ(r) = δ^−d W(r/δ) (eq. 7c), world units. @throw ParameterError as `sph` and when δ ≤ 0.
  double scaled_sph(double r, double delta) const;

  /// d/dr W^δ(r) = δ^−(d+1) W′(r/δ), world units, so (x − y)·∇_x W^δ = −ζ_δ (eq. 7d, 7e).
  /// @throw ParameterError as `sph` and when δ ≤ 0.
  double scaled_sph_derivative(double r, double delta) const;

  /// Radii in (0, 1) where ζ or W is not smooth (quadrature must split there): {1/3, 2/3} for the
  /// quintic spline, none for the others. Sorted ascending.
  std::vector<double> breakpoints() const;

 private:
  KernelKind kind_;
  int dimension_;
  KernelOptions options_;
  double normalisation_;
};

/// Builds `Kernel(parse_kernel_kind(name), dimension, options)`.
/// @throw ParameterError for an unknown name (the message lists the valid ones) or dimension.
Kernel make_kernel(const std::string& name, int dimension, const KernelOptions& options = {});

/// ∫_{B_1} ζ(|x|) dx by Gauss–Legendre quadrature of |S^{d−1}| ∫_0^1 ζ(r) r^{d−1} dr split at the
/// breakpoints; equals d (eq. 1) to round-off for every kernel here.
double interaction_mass(const Kernel& kernel);

/// m₂ = ∫_{B_1} ζ(|x|) x_1² / |x|² dx, the moment the asymptotically compatible stencil correction
/// matches: L_δ x_1² = 2 ∫ z_1²/|z|² ζ_δ(|z|) dz = 2 m₂ (κ ≡ 1, ψ = 2, eq. 2), which is Δ x_1² = 2
/// only when m₂ = 1. By symmetry the angular mean of x_1²/|x|² is 1/d, so m₂ = (1/d) ∫ζ = 1 for ζ
/// normalised to eq. (1); computed here by radial quadrature of ζ, so it checks the normalisation.
double second_moment(const Kernel& kernel);

/// Fourier symbol λ(k) = ∫_{B_1} ζ(|z|) (1 − cos(k z_1)) / |z|² dz of the unit-horizon operator, so
/// that L_δ e^{i k·x} = −2 λ(|k| δ)/δ² e^{i k·x} (κ ≡ 1, ψ = 2). λ ≈ m₂ k²/2 for small k; λ > 0
/// for k ≠ 0 is positivity of −L_δ ([14]). Radially: |S^{d−1}| ∫_0^1 ζ(r) r^{d−3} A_d(kr) dr with
/// A_1 = 1 − cos x, A_2 = 1 − J_0(x), A_3 = 1 − sin(x)/x (the sphere means of 1 − cos(x θ_1)).
/// @param kernel the kernel ζ, in its own dimension d (1, 2 or 3).
/// @param wavenumber k ≥ 0 in units of 1/δ (the quadrature uses about one 20-point panel per
///   half-oscillation; checked against brute-force quadrature to 1e-9 for k ≤ 20).
/// @return λ(k), dimensionless; 0 at k = 0.
/// @throw ParameterError when k is negative or not finite.
double fourier_symbol(const Kernel& kernel, double wavenumber);

/// W̄(t) = ∫_{R^{d−1}} W(√(t² + |y|²)) dy, the 1D marginal of the SPH kernel on the unit ball (so
/// ∫_R W̄ = 1): the profile of n·∇(χ * W) across a flat boundary, the CSR and SPH layers' shape.
/// t in units of the support (|t| ≥ 1 gives 0). @throw ParameterError when !kernel.has_sph().
double sph_marginal(const Kernel& kernel, double t);

}  // namespace nlgeo
