#include "apps/geometry_warnings.hpp"

#include <cmath>
#include <sstream>

namespace nlgeo::app {

std::string short_number(double v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}

double thin_wall_sheet_nodes(double width, double h) { return std::pow(2.0 * width / h, 2); }

std::optional<std::string> thin_wall_warning(const ThinFeature& thin, double width, double h, const std::string& effect,
                                             const Knobs& knobs) {
  if (thin.nodes == 0 || static_cast<double>(thin.nodes) < thin_wall_sheet_nodes(width, h)) return std::nullopt;
  const Vec3& p = thin.where;
  return "the part has walls thinner than 2 x " + short_number(width) + " = " + short_number(2.0 * width) + ": the thinnest is about " +
         short_number(2.0 * thin.half_thickness) + " thick near (" + short_number(p[0]) + ", " + short_number(p[1]) + ", " +
         short_number(p[2]) + "), " + std::to_string(thin.nodes) + " nodes; " + effect + ". Use " + knobs.widths + " below " +
         short_number(thin.half_thickness) + " (with " + knobs.spacing + " below " + short_number(thin.half_thickness / 3.0) +
         ") to resolve it";
}

std::optional<std::string> gap_warning(const ThinFeature& gap, double delta, double h, const Knobs& knobs) {
  if (gap.nodes == 0 || static_cast<double>(gap.nodes) < thin_wall_sheet_nodes(0.5 * delta, h)) return std::nullopt;
  const Vec3& p = gap.where;
  const double width = 2.0 * gap.half_thickness;
  return "two parts of the surface face each other across gaps narrower than the horizon " + short_number(delta) +
         ": the narrowest is about " + short_number(width) + " wide near (" + short_number(p[0]) + ", " + short_number(p[1]) + ", " +
         short_number(p[2]) + "), " + std::to_string(gap.nodes) +
         " nodes; the nonlocal interaction reaches across the gap there, so the solution flows through it as if it were part of the "
         "domain. Use " +
         knobs.widths + " below " + short_number(width) + " (with " + knobs.spacing + " below " + short_number(width / 3.0) +
         ") to resolve it";
}

std::optional<std::string> layer_area_warning(double layer_sum, double area, const std::string& hint) {
  const double error = area > 0.0 ? (layer_sum - area) / area : 0.0;
  if (!(std::abs(error) > 0.05)) return std::nullopt;
  return "the boundary layer sums to " + short_number(layer_sum) + " but the surface area is " + short_number(area) + " (" +
         short_number(100.0 * error) + "%): every boundary flux enters with that error. " + hint;
}

}  // namespace nlgeo::app
