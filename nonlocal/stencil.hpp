// The shared interior stencil of the discrete nonlocal operator (paper eq. 2, 8b): on a uniform
// grid of spacing h a point's neighbours are the integer offsets o with 0 < |o| h ≤ δ (and a
// non-zero kernel value), so every interior row uses the same offsets and weights.
#pragma once

#include <array>
#include <functional>
#include <vector>

namespace nlgeo {

/// One neighbour offset of the stencil and its quadrature weight.
struct StencilOffset {
  /// Integer offset (unused axes 0).
  std::array<int, 3> offset{0, 0, 0};
  /// w_o = ζ_δ(|o| h) / (|o| h)² · h^d (times the moment correction), units 1/length².
  double weight = 0.0;
};

/// The interior stencil of L_δ u(x) = Σ_o ψ (u(x + o h) − u(x)) w_o, with ψ = κ(x) + κ(x + o h)
/// (= 2 for κ ≡ 1): the midpoint quadrature of eq. (2) with cell volume h^d.
struct Stencil {
  /// Spatial dimension d: 1, 2 or 3 (offsets are 0 on the unused axes).
  int dimension = 3;
  /// Grid spacing h, world units.
  double spacing = 0.0;
  /// Horizon δ, world units: every offset has 0 < |o| h ≤ δ.
  double horizon = 0.0;
  /// Offsets sorted lexicographically, symmetric (o and −o both present).
  std::vector<StencilOffset> offsets;
  /// Σ_o w_o (o_1 h)² before any correction. The continuous value is 1 for ζ normalised to eq. (1)
  /// (∫ ζ_δ(|z|) z_1²/|z|² dz = (1/d) ∫ ζ_δ = 1), so |m − 1| is the relative error of the
  /// diffusion coefficient the plain quadrature converges to at fixed δ/h.
  double second_moment = 0.0;
  /// Whether the weights were divided by second_moment (asymptotic compatibility: the operator
  /// is then exact on quadratics in the interior).
  bool moment_corrected = false;
};

/// Options of build_stencil.
struct StencilOptions {
  /// Spatial dimension d: 1, 2 or 3.
  int dimension = 3;
  /// Grid spacing h, world units (> 0).
  double spacing = 0.0;
  /// Horizon δ, world units (≥ h: at least the nearest neighbours).
  double horizon = 0.0;
  /// Rescale the weights so the discrete second moment is exact (default on).
  bool moment_correction = true;
};

/// Builds the stencil for the interaction kernel `zeta` on the unit ball (ζ(r), r in [0, 1),
/// normalised so ∫_{B_1 ⊂ R^d} ζ = d), scaled as ζ_δ(r) = δ^{−d} ζ(r/δ).
/// @throw ParameterError for d ∉ {1,2,3}, h ≤ 0, δ ≤ h (no neighbours: every kernel vanishes at r = δ), or a kernel whose
///        discrete second moment is not positive.
Stencil build_stencil(const StencilOptions& options, const std::function<double(double)>& zeta);

/// Applies the stencil with κ ≡ 1 (ψ = 2) to a function at world point x:
/// Σ_o 2 (u(x + o h) − u(x)) w_o. For tests and interior rows of smooth data.
double apply_stencil(const Stencil& stencil, const std::function<double(const std::array<double, 3>&)>& u, const std::array<double, 3>& x);

}  // namespace nlgeo
