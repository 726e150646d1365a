#include "nonlocal/kernels.hpp"

#include <numbers>
#include <string>

#include "geometry/errors.hpp"

namespace nlgeo {
namespace {

void require_dimension(int dimension) {
  if (dimension < 1 || dimension > 3)
    throw ParameterError("dimension must be 1, 2 or 3, got " + std::to_string(dimension));
}

}  // namespace

double unit_ball_volume(int dimension) {
  require_dimension(dimension);
  constexpr double pi = std::numbers::pi;
  return dimension == 1 ? 2.0 : dimension == 2 ? pi : 4.0 * pi / 3.0;
}

double unit_sphere_area(int dimension) {
  require_dimension(dimension);
  constexpr double pi = std::numbers::pi;
  return dimension == 1 ? 2.0 : dimension == 2 ? 2.0 * pi : 4.0 * pi;
}

double constant_kernel(int dimension, double r) {
  return r >= 0.0 && r < 1.0 ? static_cast<double>(dimension) / unit_ball_volume(dimension) : 0.0;
}

}  // namespace nlgeo
