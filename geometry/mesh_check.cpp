#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <unordered_map>

#include <nlgeo/geometry/degenerate_faces.hpp>
#include <nlgeo/geometry/hole_filling.hpp>
#include <nlgeo/geometry/mesh_check.hpp>
#include <nlgeo/geometry/mesh_orientation.hpp>
#include <nlgeo/geometry/winding_number.hpp>

namespace nlgeo {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;

struct EdgeUse {
  int triangle;
  bool forward;  // traversed from the smaller to the larger vertex index
};

using EdgeKey = std::uint64_t;
EdgeKey edge_key(int a, int b) {
  const auto lo = static_cast<std::uint64_t>(std::min(a, b)), hi = static_cast<std::uint64_t>(std::max(a, b));
  return (lo << 32) | hi;
}

bool is_degenerate(const TriangleMesh& mesh, std::size_t t) {
  const auto& tri = mesh.triangles[t];
  return tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] || !(triangle_area(mesh, static_cast<int>(t)) > 0.0);
}

/// Undirected edge → the non-degenerate triangles using it, in triangle order (deterministic).
/// Zero-area triangles are no part of the surface: a collapsed (a, a, c) would otherwise use edge
/// ac twice, once each way, and turn a manifold edge into a non-manifold one.
std::unordered_map<EdgeKey, std::vector<EdgeUse>> edge_uses(const TriangleMesh& mesh) {
  std::unordered_map<EdgeKey, std::vector<EdgeUse>> uses;
  uses.reserve(mesh.triangles.size() * 2);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (is_degenerate(mesh, t)) continue;
    const auto& tri = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      const int a = tri[static_cast<std::size_t>(k)], b = tri[static_cast<std::size_t>((k + 1) % 3)];
      if (a == b) continue;
      uses[edge_key(a, b)].push_back({static_cast<int>(t), a < b});
    }
  }
  return uses;
}

std::int64_t count_self_intersections(const TriangleMesh& mesh, std::int64_t cap, bool* capped, std::vector<int>* involved) {
  std::vector<Point> points;
  points.reserve(mesh.vertices.size());
  for (const Vec3& v : mesh.vertices) points.emplace_back(v[0], v[1], v[2]);
  std::vector<std::vector<std::size_t>> polygons;
  std::vector<std::size_t> source;  // polygon → mesh triangle
  polygons.reserve(mesh.triangles.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (is_degenerate(mesh, t)) continue;  // CGAL's predicates assume non-degenerate triangles
    const auto& tri = mesh.triangles[t];
    polygons.push_back({static_cast<std::size_t>(tri[0]), static_cast<std::size_t>(tri[1]), static_cast<std::size_t>(tri[2])});
    source.push_back(t);
  }
  namespace PMP = CGAL::Polygon_mesh_processing;
  // Orienting the soup splits non-manifold vertices so the soup becomes a valid halfedge mesh
  // (geometry unchanged; polygons keep their order, so face i is polygon i).
  PMP::orient_polygon_soup(points, polygons);
  SurfaceMesh sm;
  PMP::polygon_soup_to_polygon_mesh(points, polygons, sm);
  std::vector<std::pair<SurfaceMesh::Face_index, SurfaceMesh::Face_index>> pairs;
  // Ask for more than the cap: some reported pairs are dropped below.
  const std::int64_t ask = std::min<std::int64_t>(std::numeric_limits<unsigned>::max(), 2 * cap + static_cast<std::int64_t>(source.size()));
  PMP::self_intersections(faces(sm), sm, std::back_inserter(pairs), CGAL::parameters::maximum_number(static_cast<unsigned>(ask)));
  // Splitting a non-manifold vertex makes triangles that shared it look disjoint to CGAL, which
  // then reports them as intersecting where they merely touch: drop pairs that share a vertex
  // of the welded mesh (CGAL's own rule for adjacent faces).
  const bool order_kept = sm.number_of_faces() == source.size();
  std::int64_t count = 0;
  for (const auto& [f, g] : pairs) {
    if (order_kept) {
      const auto& a = mesh.triangles[source[static_cast<std::size_t>(f.idx())]];
      const auto& b = mesh.triangles[source[static_cast<std::size_t>(g.idx())]];
      const bool share = std::any_of(a.begin(), a.end(), [&](int v) { return std::find(b.begin(), b.end(), v) != b.end(); });
      if (share) continue;
      involved->push_back(static_cast<int>(source[static_cast<std::size_t>(f.idx())]));
      involved->push_back(static_cast<int>(source[static_cast<std::size_t>(g.idx())]));
    }
    if (++count >= cap) break;
  }
  *capped = count >= cap;
  return count;
}

/// The volume each edge-connected piece of the (oriented) surface encloses once each of its holes
/// is closed by a fan about its loop's centroid: the one rule of "encloses a volume", however many
/// pieces there are. A triangle, a flat sheet or two pieces facing each other close onto
/// themselves (0); faces that cancel in pairs enclose 0; a closed body, a bowl or a scan with
/// holes enclose theirs. Summed about each piece's own centre (round-off ~ ε size³ per face),
/// returned as the largest |V| over the pieces relative to that piece's area^(3/2).
double largest_capped_volume(const TriangleMesh& mesh, const OrientationResult& pieces) {
  const auto count = static_cast<std::size_t>(pieces.components);
  std::vector<double> volume(count, 0.0), area(count, 0.0);
  std::vector<BoundingBox> box(count, BoundingBox{{HUGE_VAL, HUGE_VAL, HUGE_VAL}, {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL}});
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (int v : mesh.triangles[t]) {
      BoundingBox& b = box[static_cast<std::size_t>(pieces.component[t])];
      for (std::size_t a = 0; a < 3; ++a) {
        b.min[a] = std::min(b.min[a], mesh.vertices[static_cast<std::size_t>(v)][a]);
        b.max[a] = std::max(b.max[a], mesh.vertices[static_cast<std::size_t>(v)][a]);
      }
    }
  auto centre = [&](std::size_t c) { return 0.5 * (box[c].min + box[c].max); };
  auto cone = [](const Vec3& o, const Vec3& a, const Vec3& b, const Vec3& c) { return dot(a - o, cross(b - o, c - o)) / 6.0; };
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto c = static_cast<std::size_t>(pieces.component[t]);
    if (is_degenerate(mesh, t) || !pieces.orientable[c]) continue;
    const auto& f = mesh.triangles[t];
    const Vec3 &a = mesh.vertices[static_cast<std::size_t>(f[0])], &b = mesh.vertices[static_cast<std::size_t>(f[1])],
               &d = mesh.vertices[static_cast<std::size_t>(f[2])];
    volume[c] += cone(centre(c), a, b, d);
    area[c] += 0.5 * norm(cross(b - a, d - a));
  }
  for (const BoundaryLoop& loop : boundary_loops(mesh)) {
    const auto c = static_cast<std::size_t>(pieces.component[static_cast<std::size_t>(loop.faces[0])]);
    if (!pieces.orientable[c]) continue;
    const Vec3 g = loop_geometry(mesh, loop).centroid;
    for (std::size_t k = 0; k < loop.vertices.size(); ++k)  // the cap walks the loop the way its patch would
      volume[c] += cone(centre(c), g, mesh.vertices[static_cast<std::size_t>(loop.vertices[k])],
                        mesh.vertices[static_cast<std::size_t>(loop.vertices[(k + 1) % loop.vertices.size()])]);
  }
  double largest = 0.0;
  for (std::size_t c = 0; c < count; ++c)
    if (area[c] > 0.0) largest = std::max(largest, std::abs(volume[c]) / std::pow(area[c], 1.5));
  return largest;
}

/// Below this, a piece's capped volume relative to its area^(3/2) is round-off (a sphere's is 0.094,
/// a closed plate 1:10⁴ thin about 4e-5).
constexpr double kEnclosedVolume = 1e-9;

}  // namespace

OrientationResult consistent_orientation(const TriangleMesh& mesh) {
  const auto uses = edge_uses(mesh);
  const std::size_t n = mesh.triangles.size();
  // Adjacency over manifold edges only: a non-manifold edge gives no orientation constraint.
  std::vector<std::vector<std::pair<int, bool>>> adjacent(n);  // (neighbour, must_differ)
  std::vector<std::vector<int>> touching(n);                   // any shared edge, for components
  // Iterate edges in a fixed order so results never depend on hash order.
  std::vector<EdgeKey> keys;
  keys.reserve(uses.size());
  for (const auto& [key, list] : uses) keys.push_back(key);
  std::sort(keys.begin(), keys.end());
  for (EdgeKey key : keys) {
    const auto& list = uses.at(key);
    for (std::size_t i = 1; i < list.size(); ++i) {
      touching[static_cast<std::size_t>(list[0].triangle)].push_back(list[i].triangle);
      touching[static_cast<std::size_t>(list[i].triangle)].push_back(list[0].triangle);
    }
    if (list.size() == 2) {
      // Consistent neighbours traverse the shared edge in opposite directions.
      const bool same_direction = list[0].forward == list[1].forward;
      adjacent[static_cast<std::size_t>(list[0].triangle)].push_back({list[1].triangle, same_direction});
      adjacent[static_cast<std::size_t>(list[1].triangle)].push_back({list[0].triangle, same_direction});
    }
  }
  OrientationResult result;
  result.flip.assign(n, false);
  result.component.assign(n, -1);
  std::vector<char> assigned(n, 0);
  for (std::size_t seed = 0; seed < n; ++seed) {
    if (result.component[seed] >= 0 || is_degenerate(mesh, seed)) continue;
    const int comp = static_cast<int>(result.components++);
    // Component by any shared edge.
    std::deque<int> queue{static_cast<int>(seed)};
    result.component[seed] = comp;
    std::vector<int> members;
    while (!queue.empty()) {
      const int t = queue.front();
      queue.pop_front();
      members.push_back(t);
      for (int u : touching[static_cast<std::size_t>(t)]) {
        if (result.component[static_cast<std::size_t>(u)] < 0) {
          result.component[static_cast<std::size_t>(u)] = comp;
          queue.push_back(u);
        }
      }
    }
    // Orientation by parity propagation over manifold edges.
    bool orientable = true;
    for (int start : members) {
      if (assigned[static_cast<std::size_t>(start)]) continue;
      assigned[static_cast<std::size_t>(start)] = 1;
      queue.assign(1, start);
      while (!queue.empty()) {
        const int t = queue.front();
        queue.pop_front();
        for (const auto& [u, differ] : adjacent[static_cast<std::size_t>(t)]) {
          const bool want = result.flip[static_cast<std::size_t>(t)] != differ;
          if (!assigned[static_cast<std::size_t>(u)]) {
            assigned[static_cast<std::size_t>(u)] = 1;
            result.flip[static_cast<std::size_t>(u)] = want;
            queue.push_back(u);
          } else if (result.flip[static_cast<std::size_t>(u)] != want) {
            orientable = false;
          }
        }
      }
    }
    if (!orientable) ++result.non_orientable_components;
    result.orientable.push_back(orientable);
  }
  // A zero-area triangle has no edges of its own: it joins the component of a surface triangle
  // sharing one of its corners, or else a component of zero-area triangles.
  std::vector<int> vertex_component(mesh.vertices.size(), -1);
  for (std::size_t t = 0; t < n; ++t)
    if (result.component[t] >= 0)
      for (int v : mesh.triangles[t]) vertex_component[static_cast<std::size_t>(v)] = result.component[t];
  for (std::size_t t = 0; t < n; ++t) {
    if (result.component[t] >= 0) continue;
    for (int v : mesh.triangles[t])
      if (result.component[t] < 0) result.component[t] = vertex_component[static_cast<std::size_t>(v)];
    if (result.component[t] < 0) {
      result.component[t] = static_cast<int>(result.components++);
      result.orientable.push_back(true);
    }
    for (int v : mesh.triangles[t])
      if (vertex_component[static_cast<std::size_t>(v)] < 0) vertex_component[static_cast<std::size_t>(v)] = result.component[t];
  }
  // Closed: no boundary or non-manifold edge, and some surface (a component of zero-area
  // triangles only bounds nothing).
  result.closed.assign(static_cast<std::size_t>(result.components), false);
  for (std::size_t t = 0; t < n; ++t)
    if (!is_degenerate(mesh, t)) result.closed[static_cast<std::size_t>(result.component[t])] = true;
  for (const auto& [key, list] : uses)
    if (list.size() != 2)
      for (const EdgeUse& use : list)
        result.closed[static_cast<std::size_t>(result.component[static_cast<std::size_t>(use.triangle)])] = false;
  return result;
}

MeshReport check_mesh(const TriangleMesh& mesh, const MeshCheckOptions& options) {
  MeshReport r;
  r.vertices = static_cast<std::int64_t>(mesh.vertices.size());
  r.triangles = static_cast<std::int64_t>(mesh.triangles.size());
  r.bounds = bounding_box(mesh);
  r.area = surface_area(mesh);
  r.signed_volume = signed_volume(mesh);
  std::vector<int> defects;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (!is_degenerate(mesh, t)) continue;
    ++r.degenerate_faces;
    defects.push_back(static_cast<int>(t));
    if (r.degenerate_where.size() < 16) r.degenerate_where.push_back(triangle_centroid(mesh, static_cast<int>(t)));
  }

  const auto uses = edge_uses(mesh);
  for (const auto& [key, list] : uses) {
    if (list.size() == 1)
      ++r.boundary_edges;
    else if (list.size() > 2)
      ++r.non_manifold_edges;
    else if (list[0].forward == list[1].forward)
      ++r.orientation_conflicts;
    if (list.size() != 2 || list[0].forward == list[1].forward)
      for (const EdgeUse& use : list) defects.push_back(use.triangle);
  }
  const OrientationResult orientation = consistent_orientation(mesh);
  r.components = orientation.components;
  r.non_orientable_components = orientation.non_orientable_components;
  r.closed = r.boundary_edges == 0 && r.non_manifold_edges == 0;
  if (r.boundary_edges > 0) r.holes = find_holes(mesh);
  r.consistently_oriented = r.orientation_conflicts == 0 && r.non_orientable_components == 0;
  r.outward = r.closed && r.consistently_oriented && r.signed_volume > 0.0;

  std::vector<std::int64_t> per_region(mesh.region_names.size(), 0);
  for (int region : mesh.triangle_region) ++per_region[static_cast<std::size_t>(region)];
  for (std::size_t i = 0; i < mesh.region_names.size(); ++i) r.regions.push_back({mesh.region_names[i], per_region[i]});

  if (options.self_intersections && r.triangles > r.degenerate_faces) {
    try {
      r.self_intersections =
          count_self_intersections(mesh, options.self_intersection_cap, &r.self_intersections_capped, &r.self_intersecting_triangles);
      std::sort(r.self_intersecting_triangles.begin(), r.self_intersecting_triangles.end());
      r.self_intersecting_triangles.erase(std::unique(r.self_intersecting_triangles.begin(), r.self_intersecting_triangles.end()),
                                          r.self_intersecting_triangles.end());
      defects.insert(defects.end(), r.self_intersecting_triangles.begin(), r.self_intersecting_triangles.end());
    } catch (const std::exception& e) {
      r.warnings.push_back(std::string("self-intersection test failed: ") + e.what());
    }
  }

  std::sort(defects.begin(), defects.end());
  defects.erase(std::unique(defects.begin(), defects.end()), defects.end());
  r.defect_triangles = std::move(defects);

  // Usability for a signed distance, judged on the mesh as sdf and solve orient it.
  r.orientation = outward_orientation(mesh, orientation);
  if (r.triangles == r.degenerate_faces) {
    r.unusable_reason = "every triangle has zero area: the surface encloses nothing";
  } else if (r.non_orientable_components == r.components) {
    r.unusable_reason = "the surface is non-orientable (like a Moebius band): it has no inside, so no signed distance exists";
  } else if (const TriangleMesh& oriented = r.orientation.changes_anything() ? apply_orientation(mesh, r.orientation) : mesh;
             largest_capped_volume(oriented, orientation) <= kEnclosedVolume) {
    r.unusable_reason = "the surface encloses no volume: with each of its holes closed by a flat cap, none of its " +
                        std::to_string(r.components) + (r.components == 1 ? " piece" : " pieces") +
                        " encloses one (as a flat sheet, an open patch, pieces facing each other or faces that cancel in pairs)";
  } else {
    r.usable_for_signed_distance = true;
  }
  if (r.boundary_edges > 0)
    r.warnings.push_back("open surface: " + std::to_string(r.boundary_edges) + " boundary edges in " + std::to_string(r.holes.size()) +
                         (r.holes.size() == 1 ? " hole" : " holes") +
                         "; the signed distance takes its sign from the generalised winding number; solve fills the small holes, "
                         "--repair every one");
  if (r.non_manifold_edges > 0) r.warnings.push_back(std::to_string(r.non_manifold_edges) + " non-manifold edges");
  if (r.orientation.changes_anything())
    r.orientation_warning = "inconsistent orientation (" + describe(r.orientation, r.orientation_conflicts) + "): sdf and solve reverse " +
                            std::to_string(r.orientation.flipped.size()) +
                            " triangles automatically; --repair --save writes the oriented mesh";
  if (r.non_orientable_components > 0 && r.usable_for_signed_distance)
    r.warnings.push_back(std::to_string(r.non_orientable_components) + " non-orientable components");
  if (r.degenerate_faces > 0) r.warnings.push_back(std::to_string(r.degenerate_faces) + " zero-area triangles; --repair removes them");
  if (r.self_intersections > 0) r.warnings.push_back(std::to_string(r.self_intersections) + " self-intersecting triangle pairs");
  return r;
}

TriangleMesh repair_mesh(const TriangleMesh& mesh, const MeshRepairOptions& options, MeshRepairLog* log) {
  MeshRepairLog local;
  TriangleMesh out = mesh;
  if (options.remove_degenerate) {
    DegenerateFaceLog absorbed;
    out = absorb_degenerate_faces(out, degenerate_face_tolerance(out), &absorbed);
    local.removed_degenerate = absorbed.degenerate_faces;
  }
  if (options.stitch) {
    // Snap vertices to a lattice of the tolerance and merge those that land together and are
    // within tolerance of the cell's first vertex: deterministic, O(n log n).
    const double tol = options.stitch_tolerance * bounding_box(out).diagonal();
    if (tol > 0.0) {
      std::map<std::array<std::int64_t, 3>, std::vector<int>> cells;
      std::vector<int> remap(out.vertices.size());
      std::vector<Vec3> vertices;
      for (std::size_t v = 0; v < out.vertices.size(); ++v) {
        const Vec3& p = out.vertices[v];
        const std::array<std::int64_t, 3> cell{static_cast<std::int64_t>(std::floor(p[0] / tol)),
                                               static_cast<std::int64_t>(std::floor(p[1] / tol)),
                                               static_cast<std::int64_t>(std::floor(p[2] / tol))};
        int found = -1;
        for (std::int64_t dz = -1; dz <= 1 && found < 0; ++dz)
          for (std::int64_t dy = -1; dy <= 1 && found < 0; ++dy)
            for (std::int64_t dx = -1; dx <= 1 && found < 0; ++dx) {
              const auto it = cells.find({cell[0] + dx, cell[1] + dy, cell[2] + dz});
              if (it == cells.end()) continue;
              for (int w : it->second)
                if (norm(vertices[static_cast<std::size_t>(w)] - p) <= tol) {
                  found = w;
                  break;
                }
            }
        if (found < 0) {
          found = static_cast<int>(vertices.size());
          vertices.push_back(p);
          cells[cell].push_back(found);
        } else {
          ++local.merged_vertices;
        }
        remap[v] = found;
      }
      out.vertices = std::move(vertices);
      TriangleMesh kept;
      kept.vertices = out.vertices;
      kept.region_names = out.region_names;
      for (std::size_t t = 0; t < out.triangles.size(); ++t) {
        std::array<int, 3> tri{};
        for (int k = 0; k < 3; ++k)
          tri[static_cast<std::size_t>(k)] = remap[static_cast<std::size_t>(out.triangles[t][static_cast<std::size_t>(k)])];
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) {
          ++local.removed_degenerate;
          continue;
        }
        kept.triangles.push_back(tri);
        kept.triangle_region.push_back(out.triangle_region[t]);
      }
      out = std::move(kept);
    }
  }
  if (options.orient_outward) {
    const OrientationFix fix = outward_orientation(out);
    out = apply_orientation(out, fix);
    local.flipped_triangles = static_cast<std::int64_t>(fix.flipped.size());
  }
  if (log) *log = local;
  return out;
}

}  // namespace nlgeo
