#include <algorithm>
#include <limits>
#include <memory>

#include <nlgeo/geometry/mesh_check.hpp>
#include <nlgeo/geometry/mesh_orientation.hpp>
#include <nlgeo/geometry/winding_number.hpp>

namespace nlgeo {
namespace {

/// Per component: its triangles, bounding box and (with the current flips) oriented volume.
struct Component {
  std::vector<int> triangles;
  BoundingBox box;
  double volume = 0.0;
  bool closed = false;
  bool orientable = true;
};

double cone_volume(const TriangleMesh& mesh, int t, bool flip, const Vec3& apex) {
  const auto& tri = mesh.triangles[static_cast<std::size_t>(t)];
  const Vec3 a = mesh.vertices[static_cast<std::size_t>(tri[0])] - apex;
  Vec3 b = mesh.vertices[static_cast<std::size_t>(tri[1])] - apex, c = mesh.vertices[static_cast<std::size_t>(tri[2])] - apex;
  if (flip) std::swap(b, c);
  return dot(a, cross(b, c)) / 6.0;
}

std::vector<Component> components_of(const TriangleMesh& mesh, const OrientationResult& o) {
  std::vector<Component> comps(static_cast<std::size_t>(o.components));
  for (std::size_t c = 0; c < comps.size(); ++c) {
    comps[c].closed = o.closed[c];
    comps[c].orientable = o.orientable[c];
    for (std::size_t k = 0; k < 3; ++k) {
      comps[c].box.min[k] = std::numeric_limits<double>::infinity();
      comps[c].box.max[k] = -std::numeric_limits<double>::infinity();
    }
  }
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    Component& c = comps[static_cast<std::size_t>(o.component[t])];
    c.triangles.push_back(static_cast<int>(t));
    for (int v : mesh.triangles[t])
      for (std::size_t k = 0; k < 3; ++k) {
        c.box.min[k] = std::min(c.box.min[k], mesh.vertices[static_cast<std::size_t>(v)][k]);
        c.box.max[k] = std::max(c.box.max[k], mesh.vertices[static_cast<std::size_t>(v)][k]);
      }
  }
  return comps;
}

/// Reverses every triangle of a component that has area (zero-area ones have no winding).
void reverse(const TriangleMesh& mesh, const Component& c, std::vector<bool>& flip) {
  for (int t : c.triangles)
    if (triangle_area(mesh, t) > 0.0) flip[static_cast<std::size_t>(t)] = !flip[static_cast<std::size_t>(t)];
}

/// Step 1: within each orientable component keep the winding of the larger share of its area.
void keep_majority_winding(const TriangleMesh& mesh, const std::vector<Component>& comps, std::vector<bool>& flip) {
  for (const Component& c : comps) {
    double flipped_area = 0.0, kept_area = 0.0;
    for (int t : c.triangles) (flip[static_cast<std::size_t>(t)] ? flipped_area : kept_area) += triangle_area(mesh, t);
    if (!c.orientable)
      for (int t : c.triangles) flip[static_cast<std::size_t>(t)] = false;
    else if (flipped_area > kept_area)
      reverse(mesh, c, flip);
  }
}

bool box_contains(const BoundingBox& outer, const BoundingBox& inner) {
  for (std::size_t k = 0; k < 3; ++k)
    if (inner.min[k] < outer.min[k] || inner.max[k] > outer.max[k]) return false;
  return true;
}

/// Up to 8 corners of a component's triangles, spread over its triangle list.
std::vector<Vec3> sample_vertices(const TriangleMesh& mesh, const Component& c) {
  std::vector<Vec3> points;
  const std::size_t n = c.triangles.size(), step = std::max<std::size_t>(1, n / 8);
  for (std::size_t i = 0; i < n && points.size() < 8; i += step)
    points.push_back(mesh.vertices[static_cast<std::size_t>(mesh.triangles[static_cast<std::size_t>(c.triangles[i])][i % 3])]);
  return points;
}

/// The component alone, facing outward (positive volume), for its winding number.
TriangleMesh outward_submesh(const TriangleMesh& mesh, const Component& c, const std::vector<bool>& flip) {
  TriangleMesh sub;
  sub.vertices = mesh.vertices;
  sub.region_names = {"surface"};
  for (int t : c.triangles) {
    auto tri = mesh.triangles[static_cast<std::size_t>(t)];
    if (flip[static_cast<std::size_t>(t)] != (c.volume < 0.0)) std::swap(tri[1], tri[2]);
    sub.triangles.push_back(tri);
    sub.triangle_region.push_back(0);
  }
  return sub;
}

/// Step 2: how many closed components hold each closed component entirely inside them.
std::vector<int> nesting_depths(const TriangleMesh& mesh, const std::vector<Component>& comps, const std::vector<bool>& flip) {
  std::vector<int> depth(comps.size(), 0);
  std::vector<std::unique_ptr<WindingNumber>> winding(comps.size());
  for (std::size_t c = 0; c < comps.size(); ++c) {
    if (!comps[c].closed || comps[c].volume == 0.0) continue;
    const std::vector<Vec3> samples = sample_vertices(mesh, comps[c]);
    for (std::size_t d = 0; d < comps.size(); ++d) {
      if (d == c || !comps[d].closed || comps[d].volume == 0.0 || !box_contains(comps[d].box, comps[c].box)) continue;
      if (!winding[d]) winding[d] = std::make_unique<WindingNumber>(outward_submesh(mesh, comps[d], flip));
      const bool inside = std::all_of(samples.begin(), samples.end(), [&](const Vec3& p) { return (*winding[d])(p) > 0.5; });
      depth[c] += inside ? 1 : 0;
    }
  }
  return depth;
}

}  // namespace

OrientationFix outward_orientation(const TriangleMesh& mesh) { return outward_orientation(mesh, consistent_orientation(mesh)); }

OrientationFix outward_orientation(const TriangleMesh& mesh, const OrientationResult& o) {
  OrientationFix fix;
  std::vector<Component> comps = components_of(mesh, o);
  const std::vector<bool> parity = [&] {
    std::vector<bool> f = o.flip;
    keep_majority_winding(mesh, comps, f);
    return f;
  }();
  std::vector<bool> flip = parity;
  const BoundingBox all = bounding_box(mesh);
  const Vec3 centre = 0.5 * (all.min + all.max);
  for (Component& c : comps)
    for (int t : c.triangles) c.volume += cone_volume(mesh, t, flip[static_cast<std::size_t>(t)], c.closed ? Vec3{0.0, 0.0, 0.0} : centre);

  // Closed shells by nesting depth: outward at even depth, inward (a cavity) at odd depth.
  const std::vector<int> depth = nesting_depths(mesh, comps, flip);
  double open_volume = 0.0;
  for (std::size_t c = 0; c < comps.size(); ++c) {
    Component& comp = comps[c];
    if (!comp.orientable) {
      ++fix.non_orientable_components;
      continue;
    }
    if (!comp.closed) {
      open_volume += comp.volume;
      continue;
    }
    const bool cavity = depth[c] % 2 == 1;
    fix.cavities += cavity ? 1 : 0;
    if (comp.volume != 0.0 && (comp.volume < 0.0) != cavity) {
      ++fix.reversed_closed_components;
      reverse(mesh, comp, flip);
    }
  }
  // Open pieces together: reversed when they face inward as a whole.
  if (open_volume < 0.0) {
    for (const Component& comp : comps) {
      if (comp.closed || !comp.orientable) continue;
      ++fix.reversed_open_components;
      reverse(mesh, comp, flip);
    }
  }
  for (std::size_t t = 0; t < flip.size(); ++t) {
    if (flip[t]) fix.flipped.push_back(static_cast<int>(t));
    fix.rewound_triangles += parity[t] ? 1 : 0;
  }
  return fix;
}

std::string describe(const OrientationFix& fix, std::int64_t conflicts) {
  std::string why;
  auto add = [&](std::int64_t n, const std::string& one, const std::string& many) {
    if (n > 0) why += (why.empty() ? "" : ", ") + std::to_string(n) + " " + (n == 1 ? one : many);
  };
  add(conflicts, "edge with inconsistent winding", "edges with inconsistent winding");
  add(fix.rewound_triangles, "triangle wound against its neighbours", "triangles wound against their neighbours");
  add(fix.reversed_closed_components, "closed shell facing the wrong way (solids face out, cavities in)",
      "closed shells facing the wrong way (solids face out, cavities in)");
  add(fix.reversed_open_components, "open piece facing inward", "open pieces facing inward");
  return why;
}

TriangleMesh apply_orientation(const TriangleMesh& mesh, const OrientationFix& fix) {
  TriangleMesh out = mesh;
  for (int t : fix.flipped) std::swap(out.triangles[static_cast<std::size_t>(t)][1], out.triangles[static_cast<std::size_t>(t)][2]);
  return out;
}

}  // namespace nlgeo
