#include <nlgeo/geometry/hole_filling.hpp>

// CGAL's fairing solves with Eigen only when this is defined (CGAL::Eigen3_support's definition).
#ifndef CGAL_EIGEN3_ENABLED
#define CGAL_EIGEN3_ENABLED
#endif
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Surface_mesh.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <unordered_map>

#include <nlgeo/geometry/errors.hpp>

namespace nlgeo {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;

/// Each vertex's part: the bounding-box diagonal of the edge-connected piece it belongs to.
std::vector<double> part_diagonals(const TriangleMesh& mesh) {
  std::vector<int> parent(mesh.vertices.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int v) {
    while (parent[static_cast<std::size_t>(v)] != v)
      v = parent[static_cast<std::size_t>(v)] = parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(v)])];
    return v;
  };
  for (const auto& t : mesh.triangles)
    for (int k = 1; k < 3; ++k) parent[static_cast<std::size_t>(find(t[static_cast<std::size_t>(k)]))] = find(t[0]);
  std::unordered_map<int, BoundingBox> boxes;
  for (const auto& t : mesh.triangles)
    for (int v : t) {
      const Vec3& p = mesh.vertices[static_cast<std::size_t>(v)];
      auto [it, fresh] = boxes.try_emplace(find(v), BoundingBox{p, p});
      for (std::size_t a = 0; a < 3; ++a) {
        it->second.min[a] = std::min(it->second.min[a], p[a]);
        it->second.max[a] = std::max(it->second.max[a], p[a]);
      }
    }
  std::vector<double> out(mesh.vertices.size(), 0.0);
  for (std::size_t v = 0; v < out.size(); ++v)
    if (const auto it = boxes.find(find(static_cast<int>(v))); it != boxes.end()) out[v] = it->second.diagonal();
  return out;
}

/// The faces within `rings` rings of faces around `loop`'s vertices.
std::vector<int> faces_around(const std::vector<std::vector<int>>& vertex_faces, const TriangleMesh& mesh, const BoundaryLoop& loop,
                              int rings) {
  std::vector<int> vertices = loop.vertices, faces;
  std::vector<char> seen_face(mesh.triangles.size(), 0), seen_vertex(mesh.vertices.size(), 0);
  for (int v : vertices) seen_vertex[static_cast<std::size_t>(v)] = 1;
  for (int ring = 0; ring < rings; ++ring) {
    std::vector<int> next;
    for (int v : vertices)
      for (int f : vertex_faces[static_cast<std::size_t>(v)]) {
        if (seen_face[static_cast<std::size_t>(f)]) continue;
        seen_face[static_cast<std::size_t>(f)] = 1;
        faces.push_back(f);
        for (int w : mesh.triangles[static_cast<std::size_t>(f)])
          if (!seen_vertex[static_cast<std::size_t>(w)]) {
            seen_vertex[static_cast<std::size_t>(w)] = 1;
            next.push_back(w);
          }
      }
    vertices = std::move(next);
  }
  std::sort(faces.begin(), faces.end());
  return faces;
}

/// A hole's patch in the numbering of the whole mesh: its faces, and its new vertices' positions
/// (numbered from `first_new`).
struct Patch {
  std::vector<std::array<int, 3>> faces;
  std::vector<Vec3> new_vertices;
  bool faired = false;
  std::string method;  // how it was made, for the report
  std::string failure;
};

/// Fills `loop` on a halfedge mesh of `faces` (the faces around it) with CGAL.
Patch fill_on_neighbourhood(const TriangleMesh& mesh, const std::vector<int>& faces, const BoundaryLoop& loop, int first_new) {
  Patch patch;
  std::unordered_map<int, std::size_t> local;
  std::vector<int> global;  // soup point → whole-mesh vertex
  std::vector<Point> points;
  std::vector<std::vector<std::size_t>> polygons;
  for (int f : faces) {
    std::vector<std::size_t> polygon;
    for (int v : mesh.triangles[static_cast<std::size_t>(f)]) {
      auto [it, fresh] = local.try_emplace(v, global.size());
      if (fresh) {
        global.push_back(v);
        const Vec3& p = mesh.vertices[static_cast<std::size_t>(v)];
        points.emplace_back(p[0], p[1], p[2]);
      }
      polygon.push_back(it->second);
    }
    polygons.push_back(std::move(polygon));
  }
  // A vertex where the surface is pinched (two sheets, or a hole's boundary passing twice) is
  // split into copies, as a halfedge mesh needs; the copies map back to the vertex.
  const std::size_t own = points.size();
  if (!PMP::is_polygon_soup_a_polygon_mesh(polygons)) {
    PMP::orient_polygon_soup(points, polygons);
    if (!PMP::is_polygon_soup_a_polygon_mesh(polygons)) {
      patch.failure = "the faces around it are not a manifold surface";
      return patch;
    }
  }
  std::map<std::array<double, 3>, std::size_t> by_position;
  for (std::size_t l = 0; l < own; ++l) by_position.emplace(std::array<double, 3>{points[l].x(), points[l].y(), points[l].z()}, l);
  for (std::size_t l = own; l < points.size(); ++l) global.push_back(global[by_position.at({points[l].x(), points[l].y(), points[l].z()})]);
  SurfaceMesh sm;
  PMP::polygon_soup_to_polygon_mesh(points, polygons, sm);
  if (sm.number_of_vertices() != points.size()) {
    patch.failure = "its neighbourhood could not be built as a halfedge mesh";
    return patch;
  }
  // The border halfedge on the loop's first edge, among the copies of its ends (either way round:
  // orient_polygon_soup may have turned the neighbourhood over).
  SurfaceMesh::Halfedge_index border;
  bool found = false;
  for (std::size_t a = 0; a < points.size() && !found; ++a) {
    if (global[a] != loop.vertices[0] && global[a] != loop.vertices[1]) continue;
    for (std::size_t b = 0; b < points.size() && !found; ++b) {
      if (global[b] != (global[a] == loop.vertices[0] ? loop.vertices[1] : loop.vertices[0])) continue;
      const auto [h, exists] = CGAL::halfedge(SurfaceMesh::Vertex_index(static_cast<SurfaceMesh::size_type>(a)),
                                              SurfaceMesh::Vertex_index(static_cast<SurfaceMesh::size_type>(b)), sm);
      if (exists && sm.is_border(h)) {
        border = h;
        found = true;
      }
    }
  }
  if (!found) {
    patch.failure = "its boundary is not a border of its neighbourhood";
    return patch;
  }
  // Where holes touch at a vertex, the halfedge mesh may join them into one border cycle: then
  // this hole alone is only triangulated (fill_by_triangulation).
  std::size_t cycle = 0;
  for (SurfaceMesh::Halfedge_index h = border; cycle <= loop.vertices.size(); h = sm.next(h)) {
    ++cycle;
    if (sm.next(h) == border) break;
  }
  if (cycle != loop.vertices.size()) {
    patch.failure = "it touches another hole at a vertex";
    return patch;
  }
  std::vector<SurfaceMesh::Face_index> new_faces;
  std::vector<SurfaceMesh::Vertex_index> new_vertices;
  const auto result = PMP::triangulate_refine_and_fair_hole(sm, border, std::back_inserter(new_faces), std::back_inserter(new_vertices),
                                                            CGAL::parameters::fairing_continuity(1));
  if (new_faces.empty()) {
    patch.failure = "no triangulation of its boundary was found";
    return patch;
  }
  patch.faired = std::get<0>(result);
  patch.method = patch.faired ? "triangulated, refined and faired" : "triangulated and refined (fairing did not converge)";
  std::unordered_map<std::size_t, int> numbered;  // sm vertex → whole-mesh vertex (copies to their vertex)
  for (std::size_t l = 0; l < global.size(); ++l) numbered.emplace(l, global[l]);
  for (const SurfaceMesh::Vertex_index v : new_vertices) {
    numbered.emplace(static_cast<std::size_t>(v.idx()), first_new + static_cast<int>(patch.new_vertices.size()));
    const Point& p = sm.point(v);
    patch.new_vertices.push_back({p.x(), p.y(), p.z()});
  }
  for (const SurfaceMesh::Face_index f : new_faces) {
    std::array<int, 3> tri{};
    int k = 0;
    for (const SurfaceMesh::Vertex_index v : CGAL::vertices_around_face(sm.halfedge(f), sm)) {
      if (k == 3) break;
      tri[static_cast<std::size_t>(k++)] = numbered.at(static_cast<std::size_t>(v.idx()));
    }
    if (k == 3) patch.faces.push_back(tri);
  }
  return patch;
}

/// The loop triangulated over its own vertices (a minimal-area triangulation, CGAL's
/// triangulate_hole_polyline), neither refined nor faired: a triangle hole's own face, or a hole
/// whose neighbourhood a halfedge mesh cannot hold alone. Oriented to cross the loop's edges
/// against the faces on them.
Patch fill_by_triangulation(const TriangleMesh& mesh, const BoundaryLoop& loop) {
  Patch patch;
  patch.faired = loop.vertices.size() == 3;  // a triangle's own face is the fair patch
  std::vector<Point> polyline, third;
  for (std::size_t k = 0; k < loop.vertices.size(); ++k) {
    const Vec3& p = mesh.vertices[static_cast<std::size_t>(loop.vertices[k])];
    polyline.emplace_back(p[0], p[1], p[2]);
    // The far corner of the face on edge k, which steers the triangulation away from folding over.
    const auto& f = mesh.triangles[static_cast<std::size_t>(loop.faces[k])];
    int far = f[0];
    for (int v : f)
      if (v != loop.vertices[k] && v != loop.vertices[(k + 1) % loop.vertices.size()]) far = v;
    const Vec3& q = mesh.vertices[static_cast<std::size_t>(far)];
    third.emplace_back(q[0], q[1], q[2]);
  }
  std::vector<CGAL::Triple<int, int, int>> triangles;
  if (loop.vertices.size() == 3)
    triangles.emplace_back(0, 1, 2);
  else
    PMP::triangulate_hole_polyline(polyline, third, std::back_inserter(triangles));
  if (triangles.empty()) {
    patch.failure = "no triangulation of its boundary was found";
    return patch;
  }
  patch.method = loop.vertices.size() == 3 ? "the triangle of its three corners" : "triangulated over its boundary";
  for (const auto& t : triangles)
    patch.faces.push_back({loop.vertices[static_cast<std::size_t>(t.first)], loop.vertices[static_cast<std::size_t>(t.second)],
                           loop.vertices[static_cast<std::size_t>(t.third)]});
  return patch;
}

/// Turns the patch over when it walks the loop's first edge the way the face on it does.
void orient_against_loop(Patch& patch, const BoundaryLoop& loop) {
  for (const auto& f : patch.faces)
    for (int k = 0; k < 3; ++k)
      if (f[static_cast<std::size_t>(k)] == loop.vertices[1] && f[static_cast<std::size_t>((k + 1) % 3)] == loop.vertices[0]) {
        for (auto& g : patch.faces) std::swap(g[1], g[2]);
        return;
      }
}

/// The most frequent region of the faces on the loop (the lowest id on a tie).
int loop_region(const TriangleMesh& mesh, const BoundaryLoop& loop) {
  std::map<int, int> count;
  for (int f : loop.faces) ++count[mesh.triangle_region[static_cast<std::size_t>(f)]];
  int best = 0, most = -1;
  for (const auto& [region, n] : count)
    if (n > most) {
      best = region;
      most = n;
    }
  return best;
}

}  // namespace

std::vector<BoundaryLoop> boundary_loops(const TriangleMesh& mesh) {
  // Edges of one face, walked backwards: a face's edge a → b is the border's b → a.
  const auto uses = edge_triangles(mesh, [&](int t) {
    const auto& f = mesh.triangles[static_cast<std::size_t>(t)];
    return f[0] != f[1] && f[1] != f[2] && f[0] != f[2];
  });
  struct Border {
    int from, to, face;
  };
  std::vector<Border> borders;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& f = mesh.triangles[t];
    for (int k = 0; k < 3; ++k) {
      const int a = f[static_cast<std::size_t>(k)], b = f[static_cast<std::size_t>((k + 1) % 3)];
      const auto it = uses.find(edge_key(a, b));
      if (it != uses.end() && it->second.size() == 1) borders.push_back({b, a, static_cast<int>(t)});
    }
  }
  std::unordered_map<int, std::vector<std::size_t>> leaving;  // vertex → borders starting there, in order
  for (std::size_t e = 0; e < borders.size(); ++e) leaving[borders[e].from].push_back(e);
  std::vector<char> used(borders.size(), 0);
  std::vector<BoundaryLoop> loops;
  // A walk that comes back to a vertex it passed (a hole pinched at a vertex, two holes touching
  // there) closes a simple loop at that vertex: it is cut off, and the walk goes on.
  auto close_simple_loops = [&](BoundaryLoop& walk, std::unordered_map<int, std::size_t>& at) {
    const int v = walk.vertices.back();
    const auto it = at.find(v);
    if (it == at.end()) {
      at.emplace(v, walk.vertices.size() - 1);
      return;
    }
    BoundaryLoop loop;
    loop.closed = true;
    loop.vertices.assign(walk.vertices.begin() + static_cast<std::ptrdiff_t>(it->second), walk.vertices.end() - 1);
    loop.faces.assign(walk.faces.begin() + static_cast<std::ptrdiff_t>(it->second), walk.faces.end());
    for (std::size_t k = it->second + 1; k + 1 < walk.vertices.size(); ++k) at.erase(walk.vertices[k]);
    walk.vertices.resize(it->second + 1);
    walk.faces.resize(it->second);
    loops.push_back(std::move(loop));
  };
  for (std::size_t start = 0; start < borders.size(); ++start) {
    if (used[start]) continue;
    BoundaryLoop walk;  // vertices[k] → vertices[k + 1] along faces[k]; the last vertex is where the walk stands
    std::unordered_map<int, std::size_t> at;
    walk.vertices.push_back(borders[start].from);
    at.emplace(borders[start].from, 0);
    std::size_t e = start;
    while (true) {
      used[e] = 1;
      walk.faces.push_back(borders[e].face);
      walk.vertices.push_back(borders[e].to);
      close_simple_loops(walk, at);
      if (walk.vertices.size() == 1) break;  // back at its start: the last loop closed
      std::size_t next = borders.size();
      for (std::size_t candidate : leaving[borders[e].to])
        if (!used[candidate]) {
          next = candidate;
          break;
        }
      if (next == borders.size()) break;  // an open chain: its last edge leads nowhere
      e = next;
    }
    if (walk.vertices.size() > 1) {  // what did not close
      walk.vertices.pop_back();
      loops.push_back(std::move(walk));
    }
  }
  return loops;
}

LoopGeometry loop_geometry(const TriangleMesh& mesh, const BoundaryLoop& loop) {
  LoopGeometry g;
  if (loop.vertices.empty()) return g;
  BoundingBox box{mesh.vertices[static_cast<std::size_t>(loop.vertices[0])], mesh.vertices[static_cast<std::size_t>(loop.vertices[0])]};
  for (int v : loop.vertices) {
    const Vec3& p = mesh.vertices[static_cast<std::size_t>(v)];
    g.centroid = g.centroid + p;
    for (std::size_t a = 0; a < 3; ++a) {
      box.min[a] = std::min(box.min[a], p[a]);
      box.max[a] = std::max(box.max[a], p[a]);
    }
  }
  g.centroid = (1.0 / static_cast<double>(loop.vertices.size())) * g.centroid;
  Vec3 area{0.0, 0.0, 0.0};
  for (std::size_t k = 0; k < loop.vertices.size(); ++k) {
    const Vec3 p = mesh.vertices[static_cast<std::size_t>(loop.vertices[k])] - g.centroid;
    const Vec3 q = mesh.vertices[static_cast<std::size_t>(loop.vertices[(k + 1) % loop.vertices.size()])] - g.centroid;
    area = area + 0.5 * cross(p, q);
  }
  g.flat_area = norm(area);
  if (g.flat_area > 0.0) g.normal = (1.0 / g.flat_area) * area;
  g.span = box.diagonal();
  return g;
}

std::int64_t FilledHoles::filled() const {
  return static_cast<std::int64_t>(std::count_if(holes.begin(), holes.end(), [](const HoleReport& h) { return h.filled; }));
}

std::vector<HoleReport> find_holes(const TriangleMesh& mesh) {
  std::vector<HoleReport> holes;
  const std::vector<BoundaryLoop> loops = boundary_loops(mesh);
  if (loops.empty()) return holes;
  const std::vector<double> diagonal = part_diagonals(mesh);
  for (const BoundaryLoop& loop : loops) {
    const LoopGeometry g = loop_geometry(mesh, loop);
    HoleReport hole;
    hole.boundary_edges = static_cast<std::int64_t>(loop.vertices.size());
    hole.centroid = g.centroid;
    hole.span = g.span;
    hole.part_diagonal = diagonal[static_cast<std::size_t>(loop.vertices[0])];
    holes.push_back(hole);
  }
  return holes;
}

std::string describe(const FilledHoles& filled) {
  std::int64_t edges = 0, faces = 0;
  double area = 0.0, bulge = 0.0;
  for (const HoleReport& h : filled.holes) {
    if (!h.filled) continue;
    edges += h.boundary_edges;
    faces += h.faces;
    area += h.area;
    bulge = std::max(bulge, h.plane_distance);
  }
  std::string text = "filled " + std::to_string(filled.filled()) + " of " + std::to_string(filled.holes.size()) + " holes (" +
                     std::to_string(edges) + " boundary edges; area " + format_number(area) + " in " + std::to_string(faces) +
                     " faces, at most " + format_number(bulge) + " from their planes)";
  for (const HoleReport& h : filled.holes)
    if (!h.filled) {
      text += "; " + describe(h);
      break;
    }
  return text + "; report.json lists each; nlgeo check --repair --save writes the filled mesh";
}

FilledHoles fill_holes(const TriangleMesh& mesh, const HoleFillingOptions& options) {
  FilledHoles out;
  out.mesh = mesh;
  const std::vector<BoundaryLoop> loops = boundary_loops(mesh);
  if (loops.empty()) return out;
  const std::vector<double> diagonal = part_diagonals(mesh);
  std::vector<std::vector<int>> vertex_faces(mesh.vertices.size());
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (int v : mesh.triangles[t]) vertex_faces[static_cast<std::size_t>(v)].push_back(static_cast<int>(t));
  for (const BoundaryLoop& loop : loops) {
    const LoopGeometry g = loop_geometry(out.mesh, loop);
    HoleReport hole;
    hole.boundary_edges = static_cast<std::int64_t>(loop.vertices.size());
    hole.centroid = g.centroid;
    hole.span = g.span;
    hole.part_diagonal = diagonal[static_cast<std::size_t>(loop.vertices[0])];
    std::vector<int> sorted = loop.vertices;
    std::sort(sorted.begin(), sorted.end());
    const bool closes = loop.closed && loop.vertices.size() >= 3 && std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end();
    if (options.which == HoleFilling::none) {
      hole.reason = "hole filling is off";
    } else if (!closes) {
      hole.reason = "its boundary edges do not form a simple loop";
    } else if (options.which == HoleFilling::small && hole.span > options.small_span * hole.part_diagonal) {
      hole.reason = "it spans " + format_number(hole.span) + ", more than " + format_number(options.small_span) +
                    " of its part's diagonal " + format_number(hole.part_diagonal) + " (geometry.fill_holes = \"all\" fills it)";
    } else {
      Patch patch;
      if (loop.vertices.size() > 3)
        patch = fill_on_neighbourhood(out.mesh, faces_around(vertex_faces, out.mesh, loop, options.rings), loop,
                                      static_cast<int>(out.mesh.vertices.size()));
      if (patch.faces.empty()) {
        const std::string why = patch.failure;
        patch = fill_by_triangulation(out.mesh, loop);
        if (!why.empty()) patch.method += " (" + why + ")";
      }
      if (patch.faces.empty()) hole.reason = patch.failure;
      hole.method = patch.method;
      orient_against_loop(patch, loop);
      if (!patch.faces.empty()) {
        hole.reason.clear();
        hole.filled = true;
        hole.faired = patch.faired;
        hole.faces = static_cast<std::int64_t>(patch.faces.size());
        hole.vertices = static_cast<std::int64_t>(patch.new_vertices.size());
        const int region = loop_region(out.mesh, loop);
        for (const Vec3& p : patch.new_vertices) {
          out.mesh.vertices.push_back(p);
          vertex_faces.emplace_back();
        }
        for (const auto& f : patch.faces) {
          const int t = static_cast<int>(out.mesh.triangles.size());
          out.mesh.triangles.push_back(f);
          out.mesh.triangle_region.push_back(region);
          hole.area += triangle_area(out.mesh, t);
          for (int v : f) {
            vertex_faces[static_cast<std::size_t>(v)].push_back(t);
            hole.plane_distance =
                std::max(hole.plane_distance, std::abs(dot(g.normal, out.mesh.vertices[static_cast<std::size_t>(v)] - g.centroid)));
          }
        }
      }
    }
    out.holes.push_back(hole);
  }
  return out;
}

std::string describe(const HoleReport& hole) {
  std::string text = "hole of " + std::to_string(hole.boundary_edges) + " edges at (" + format_number(hole.centroid[0]) + ", " +
                     format_number(hole.centroid[1]) + ", " + format_number(hole.centroid[2]) + ")";
  if (!hole.filled) return text + ": not filled, " + hole.reason;
  return text + ": filled with " + std::to_string(hole.faces) + (hole.faces == 1 ? " face" : " faces") + " of area " +
         format_number(hole.area) + ", at most " + format_number(hole.plane_distance) + " from the hole's plane (" + hole.method + ")";
}

}  // namespace nlgeo
