#include "apps/common/geometry_warnings.hpp"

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

namespace {

/// Bytes a run at spacing h holds at least (the lower bounds of the memory refusal): 300 a point,
/// 40 a band node of a band ±3h.
double bytes_at(const PartSize& part, double h) { return (300.0 * part.volume + 40.0 * 6.0 * h * part.area) / (h * h * h); }

}  // namespace

std::optional<std::string> thin_wall_warning(const ThinFeature& thin, double width, double h, const std::string& effect, const Knobs& knobs,
                                             const PartSize& part) {
  if (thin.nodes == 0 || static_cast<double>(thin.nodes) < thin_wall_sheet_nodes(width, h)) return std::nullopt;
  const Vec3& p = thin.where;
  const double half = thin.half_thickness, needed = half / 3.0;
  std::string text = "the part has walls thinner than 2 x " + short_number(width) + " = " + short_number(2.0 * width) +
                     ": the thinnest is about " + short_number(2.0 * half) + " thick near (" + short_number(p[0]) + ", " +
                     short_number(p[1]) + ", " + short_number(p[2]) + "), " + std::to_string(thin.nodes) + " nodes; " + effect + ". ";
  const double cost = bytes_at(part, needed);
  if (!(part.memory > 0.0) || cost <= part.memory)
    return text + "Use " + knobs.widths + " below " + short_number(half) + " (with " + knobs.spacing + " below " + short_number(needed) +
           ") to resolve it";
  // Out of reach: the finest h that fits, and the horizon it leaves in units of h.
  double fit = needed;
  while (bytes_at(part, fit) > part.memory && fit < 1e300) fit *= 1.05;
  text += "Resolving it needs " + knobs.widths + " below " + short_number(half) + " and " + knobs.spacing + " below " +
          short_number(needed) + ", at least " + short_number(cost / 1e9) + " GB, beyond the " + short_number(part.memory / 1e9) +
          " GB of this machine. What works: ";
  const double ratio = half / fit;
  if (!knobs.ratio.empty() && ratio >= 1.5 && fit < h)
    text += "a horizon of " + short_number(std::floor(ratio * 10.0) / 10.0) + "h at " + knobs.spacing + " = " + short_number(fit) + " (" +
            knobs.ratio + "), the finest that fits; ";
  text += "repair, if the wall is a defect of the mesh (a crack, an inner shell: nlgeo check --repair shows it); or accepting its effect";
  if (!knobs.measured.empty()) text += ", which " + knobs.measured + " measure";
  return text;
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
