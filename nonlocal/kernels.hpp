// Interaction kernels ζ of the nonlocal operator (paper eq. 1): radial, supported on the unit
// ball, normalised so that ∫_{B_1 ⊂ R^d} ζ(|x|) dx = d. Issue 3 adds the SPH-derived kernels.
#pragma once

namespace nlgeo {

/// Volume of the unit ball in R^d (d = 1, 2, 3): 2, π, 4π/3. @throw ParameterError otherwise.
double unit_ball_volume(int dimension);

/// Surface measure of the unit sphere S^{d−1}: 2, 2π, 4π. @throw ParameterError otherwise.
double unit_sphere_area(int dimension);

/// The constant kernel ζ(r) = d / |B_1| on r < 1, normalised for the dimension in use (eq. 1).
double constant_kernel(int dimension, double r);

}  // namespace nlgeo
