#include <algorithm>
#include <cmath>

#include <nlgeo/geometry/uniform_grid.hpp>

namespace nlgeo {

double UniformGrid::cell_volume() const { return std::pow(spacing, dimension); }

std::int64_t ActiveSet::find(const Coord& c) const {
  if (!grid.contains(c)) return -1;
  const std::int64_t key = grid.linear_index(c);
  const auto it = std::lower_bound(nodes.begin(), nodes.end(), key);
  if (it == nodes.end() || *it != key) return -1;
  return it - nodes.begin();
}

std::size_t lower_bound_near(const std::vector<std::int64_t>& keys, std::int64_t key, std::size_t near) {
  if (keys.empty()) return 0;
  near = std::min(near, keys.size() - 1);
  const std::int64_t at = keys[near];
  const auto reach = static_cast<std::size_t>(key >= at ? key - at : at - key);
  // Distinct integers: the first entry ≥ key lies within `reach` of `near`, on key's side.
  const std::size_t lo = key >= at ? near : (near > reach ? near - reach : 0);
  const std::size_t hi = key >= at ? std::min(keys.size(), near + reach + 1) : near + 1;
  return static_cast<std::size_t>(
      std::lower_bound(keys.begin() + static_cast<std::ptrdiff_t>(lo), keys.begin() + static_cast<std::ptrdiff_t>(hi), key) - keys.begin());
}

std::int64_t find_sorted_near(const std::vector<std::int64_t>& keys, std::int64_t key, std::size_t near) {
  const std::size_t at = lower_bound_near(keys, key, near);
  return at < keys.size() && keys[at] == key ? static_cast<std::int64_t>(at) : -1;
}

std::int64_t ActiveSet::find_near(const Coord& c, std::size_t from) const {
  return grid.contains(c) ? find_sorted_near(nodes, grid.linear_index(c), from) : -1;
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
