// Warnings about the geometry that `nlgeo sdf` and `nlgeo solve` both give, in the same words:
// walls thinner than what reads the distance, and a boundary layer that misses the surface area.
#pragma once

#include <optional>
#include <string>

#include <nlgeo/geometry/band_field.hpp>

namespace nlgeo::app {

/// How a command names its knobs in a hint ("delta and epsilon" and "h" for a scene, "--epsilon
/// and --horizon" and "--voxel" on the command line).
struct Knobs {
  std::string widths;
  std::string spacing;
  /// The horizon in units of h, as the command spells it ("discretization.delta = \"2h\"", or
  /// empty where there is none).
  std::string ratio;
  /// Where the run measures the effect on the area and the fluxes.
  std::string measured;
};

/// What resolving a feature would cost: the part's volume (0 for a distance field alone, which
/// builds no points) and surface area, world units, and the memory this machine has (bytes).
struct PartSize {
  double volume = 0.0, area = 0.0;
  double memory = 0.0;
};

/// A thin-wall warning when the ridge of the depth forms a sheet (a wall, not the tip of a horn):
/// at least (2 width / h)² ridge nodes shallower than `width`. It says what resolves the wall (a
/// width below its half thickness, h a third of that) and, when that grid would not fit in
/// `part.memory` (at 300 bytes a point, 40 a band node), that it is out of reach, with the
/// estimate, and what works instead: a smaller horizon in units of h at the finest h that fits,
/// repair when the wall is a defect, or accepting its effect, which the run measures.
/// @param width what reads the distance from each side (max(δ, ε), or the layer support).
/// @param effect what goes wrong there, in the user's words.
std::optional<std::string> thin_wall_warning(const ThinFeature& thin, double width, double h, const std::string& effect, const Knobs& knobs,
                                             const PartSize& part);

/// A warning when two parts of Γ face each other across a gap of the outside narrower than the
/// horizon δ (`gap` from thinnest_feature(band, δ/2, FeatureSide::outside)) over at least a patch
/// one horizon across ((δ/h)² ridge nodes): the nonlocal interaction reaches across the gap there.
std::optional<std::string> gap_warning(const ThinFeature& gap, double delta, double h, const Knobs& knobs);

/// The ridge nodes above which thin_wall_warning warns: (2 width / h)².
double thin_wall_sheet_nodes(double width, double h);

/// A warning when a boundary layer's sum misses the surface area by more than 5%: every flux then
/// enters with that error. `hint` says what to change.
std::optional<std::string> layer_area_warning(double layer_sum, double area, const std::string& hint);

/// Four significant digits, as the messages print numbers.
std::string short_number(double v);

}  // namespace nlgeo::app
