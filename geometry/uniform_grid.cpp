#include "geometry/uniform_grid.hpp"

#include <algorithm>
#include <cmath>

namespace nlgeo {

double UniformGrid::cell_volume() const { return std::pow(spacing, dimension); }

std::int64_t ActiveSet::find(const Coord& c) const {
  if (!grid.contains(c)) return -1;
  const std::int64_t key = grid.linear_index(c);
  const auto it = std::lower_bound(nodes.begin(), nodes.end(), key);
  if (it == nodes.end() || *it != key) return -1;
  return it - nodes.begin();
}

std::int64_t ActiveSet::find_near(const Coord& c, std::size_t from) const {
  if (!grid.contains(c)) return -1;
  const std::int64_t key = grid.linear_index(c), at = nodes[from];
  // Distinct sorted keys: key's entry, if any, lies within |key − at| entries of from.
  const auto reach = static_cast<std::size_t>(key >= at ? key - at : at - key);
  const auto lo = nodes.begin() + static_cast<std::ptrdiff_t>(key >= at ? from : (from > reach ? from - reach : 0));
  const auto hi = nodes.begin() + static_cast<std::ptrdiff_t>(key >= at ? std::min(nodes.size(), from + reach + 1) : from + 1);
  const auto it = std::lower_bound(lo, hi, key);
  if (it == hi || *it != key) return -1;
  return it - nodes.begin();
}

std::vector<double> expand_to_dense(const ActiveSet& active, const GridField& field, double fill) {
  const auto comps = static_cast<std::size_t>(field.components);
  std::vector<double> dense(static_cast<std::size_t>(active.grid.node_count()) * comps, fill);
  for (std::size_t a = 0; a < active.size(); ++a) {
    const auto base = static_cast<std::size_t>(active.nodes[a]) * comps;
    for (std::size_t c = 0; c < comps; ++c) dense[base + c] = field.values[a * comps + c];
  }
  return dense;
}

}  // namespace nlgeo
