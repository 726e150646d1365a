#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <vector>

#include <nlgeo/geometry/distance_band.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/exact_distance.hpp>

namespace nlgeo {
namespace {

// Distances are constructions, not predicates: double arithmetic is what we want (and fast).
using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using Triangle = Kernel::Triangle_3;
using TriangleIterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, TriangleIterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

Point to_point(const Vec3& v) { return {v[0], v[1], v[2]}; }
Vec3 to_vec(const Point& p) { return {p.x(), p.y(), p.z()}; }

}  // namespace

struct ExactDistance::Impl {
  TriangleMesh mesh;
  std::vector<Triangle> triangles;
  std::vector<int> triangle_index;  // CGAL triangle → mesh triangle (degenerate ones are skipped)
  std::vector<int> primitive_of;    // mesh triangle → CGAL triangle, −1 for skipped ones
  Tree tree;
  WindingNumber winding;
  bool closed = false;  // closed and consistently oriented: the pseudo-normal sign is exact
  // Pseudo-normals for the exact sign of closed meshes: unit face normals, edge normals (sum of
  // the two adjacent face normals) and angle-weighted vertex normals.
  std::vector<Vec3> face_normal;
  std::vector<Vec3> vertex_normal;
  std::unordered_map<std::uint64_t, Vec3> edge_normal;

  void build_pseudonormals() {
    face_normal.resize(mesh.triangles.size());
    vertex_normal.assign(mesh.vertices.size(), Vec3{0.0, 0.0, 0.0});
    edge_normal.reserve(mesh.triangles.size() * 2);
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      const auto& tri = mesh.triangles[t];
      const Vec3 n = normalized(triangle_area_normal(mesh, static_cast<int>(t)));
      face_normal[t] = n;
      if (!(triangle_area(mesh, static_cast<int>(t)) > 0.0)) continue;
      for (int k = 0; k < 3; ++k) {
        const int a = tri[static_cast<std::size_t>(k)], b = tri[static_cast<std::size_t>((k + 1) % 3)],
                  c = tri[static_cast<std::size_t>((k + 2) % 3)];
        const Vec3& pa = mesh.vertices[static_cast<std::size_t>(a)];
        const Vec3 u = normalized(mesh.vertices[static_cast<std::size_t>(b)] - pa);
        const Vec3 v = normalized(mesh.vertices[static_cast<std::size_t>(c)] - pa);
        const double angle = std::acos(std::clamp(dot(u, v), -1.0, 1.0));
        vertex_normal[static_cast<std::size_t>(a)] = vertex_normal[static_cast<std::size_t>(a)] + angle * n;
        Vec3& e = edge_normal[edge_key(a, b)];
        e = e + n;
      }
    }
  }

  Impl(const TriangleMesh& m, const ExactDistanceOptions& options) : mesh(m), winding(m, options.winding) {
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      const auto& tri = mesh.triangles[t];
      for (int c : tri)
        if (c < 0 || static_cast<std::size_t>(c) >= mesh.vertices.size())
          throw InputError("triangle " + std::to_string(t) + " references vertex " + std::to_string(c) + " of " +
                           std::to_string(mesh.vertices.size()));
      if (!(triangle_area(mesh, static_cast<int>(t)) > 0.0)) continue;  // a zero-area face has no interior to be closest to
      triangles.emplace_back(to_point(mesh.vertices[static_cast<std::size_t>(tri[0])]),
                             to_point(mesh.vertices[static_cast<std::size_t>(tri[1])]),
                             to_point(mesh.vertices[static_cast<std::size_t>(tri[2])]));
      triangle_index.push_back(static_cast<int>(t));
    }
    primitive_of.assign(mesh.triangles.size(), -1);
    for (std::size_t i = 0; i < triangle_index.size(); ++i) primitive_of[static_cast<std::size_t>(triangle_index[i])] = static_cast<int>(i);
    if (triangles.empty()) throw InputError("the mesh has no triangle of non-zero area; nothing to measure a distance to");
    tree.insert(triangles.begin(), triangles.end());
    tree.build();
    tree.accelerate_distance_queries();
    build_pseudonormals();
    closed = is_closed_and_oriented(mesh);
  }
};

ExactDistance::ExactDistance(const TriangleMesh& mesh, const ExactDistanceOptions& options)
    : impl_(std::make_unique<Impl>(mesh, options)) {}

ExactDistance::~ExactDistance() = default;

const TriangleMesh& ExactDistance::mesh() const { return impl_->mesh; }

double ExactDistance::unsigned_distance(const Vec3& x, Vec3* closest, int* triangle) const {
  const auto [point, primitive] = impl_->tree.closest_point_and_primitive(to_point(x));
  const Vec3 p = to_vec(point);
  if (closest) *closest = p;
  if (triangle) *triangle = impl_->triangle_index[static_cast<std::size_t>(primitive - impl_->triangles.begin())];
  return norm(x - p);
}

void ExactDistance::triangles_near(const Vec3& x, double radius, std::vector<int>& out) const {
  const CGAL::Bbox_3 box(x[0] - radius, x[1] - radius, x[2] - radius, x[0] + radius, x[1] + radius, x[2] + radius);
  std::vector<Tree::Primitive_id> hits;
  impl_->tree.all_intersected_primitives(box, std::back_inserter(hits));
  for (const auto& id : hits) out.push_back(impl_->triangle_index[static_cast<std::size_t>(id - impl_->triangles.begin())]);
}

double ExactDistance::unsigned_distance_with_hint(const Vec3& x, const Vec3& hint, int hint_triangle, Vec3* closest, int* triangle) const {
  const int hint_primitive = impl_->primitive_of.at(static_cast<std::size_t>(hint_triangle));
  if (hint_primitive < 0) return unsigned_distance(x, closest, triangle);
  // CGAL takes the hint as the best candidate so far: its point must lie on its primitive.
  const auto [point, primitive] =
      impl_->tree.closest_point_and_primitive(to_point(x), {to_point(hint), impl_->triangles.begin() + hint_primitive});
  const Vec3 p = to_vec(point);
  if (closest) *closest = p;
  if (triangle) *triangle = impl_->triangle_index[static_cast<std::size_t>(primitive - impl_->triangles.begin())];
  return norm(x - p);
}

bool ExactDistance::inside(const Vec3& x) const { return impl_->winding.inside(x); }
double ExactDistance::winding_number(const Vec3& x) const { return impl_->winding(x); }

bool ExactDistance::inside_closed(const Vec3& x, int triangle) const {
  const Impl& m = *impl_;
  const auto& tri = m.mesh.triangles[static_cast<std::size_t>(triangle)];
  // Classify the closest feature exactly by the Voronoi-region tests of the point–triangle
  // distance (a tolerance on barycentric coordinates misclassifies corners and flips signs).
  Vec3 q{};
  int feature = 0;
  point_triangle_squared_distance(x, m.mesh.vertices[static_cast<std::size_t>(tri[0])], m.mesh.vertices[static_cast<std::size_t>(tri[1])],
                                  m.mesh.vertices[static_cast<std::size_t>(tri[2])], &q, &feature);
  Vec3 normal = m.face_normal[static_cast<std::size_t>(triangle)];
  if (feature >= 1 && feature <= 3) {
    normal = m.vertex_normal[static_cast<std::size_t>(tri[static_cast<std::size_t>(feature - 1)])];
  } else if (feature >= 4) {
    const std::size_t k = static_cast<std::size_t>(feature - 4);  // edge (k, k+1)
    const auto it = m.edge_normal.find(edge_key(tri[k], tri[(k + 1) % 3]));
    if (it != m.edge_normal.end()) normal = it->second;
  }
  return dot(x - q, normal) < 0.0;
}

SurfacePoint ExactDistance::query(const Vec3& x) const {
  SurfacePoint sp;
  const double d = unsigned_distance(x, &sp.closest, &sp.triangle);
  const bool is_inside = impl_->closed ? inside_closed(x, sp.triangle) : inside(x);
  const double sign = is_inside ? -1.0 : 1.0;
  sp.s = sign * d;
  sp.region = impl_->mesh.triangle_region.empty() ? 0 : impl_->mesh.triangle_region[static_cast<std::size_t>(sp.triangle)];
  const Vec3 face = normalized(triangle_area_normal(impl_->mesh, sp.triangle));
  const double scale = norm(x) + norm(sp.closest) + 1.0;
  if (d > 1e-12 * scale) {
    sp.normal = (sign / d) * (x - sp.closest);
  } else {
    sp.normal = face;
  }
  return sp;
}

}  // namespace nlgeo
