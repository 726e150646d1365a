#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/winding_number.hpp>

namespace nlgeo {
namespace {

constexpr double kInverseFourPi = 0.25 * std::numbers::inv_pi;

// The median split halves every range, so depth <= ceil(log2 #T) + 1 <= 33 for int-sized meshes;
// the traversal stack never holds more than depth + 1 entries.
constexpr int kStackCapacity = 64;

// Signed solid angle of triangle (A, B, C) seen from q, Van Oosterom & Strackee (1983):
//   tan(Ω/2) = det[a b c] / (|a||b||c| + (a·b)|c| + (b·c)|a| + (c·a)|b|),  a, b, c = corners − q.
// det[a b c] = a · ((b − a) × (c − a)); the edge form is taken because the world-space edge cross
// product is accurate for far, small triangles, whereas b × c cancels badly there. Positive when q
// sees the triangle's back side, i.e. q is inside an outward-oriented mesh. atan2 keeps q at a
// corner finite (atan2(0, 0) = 0).
double solid_angle(const Vec3& A, const Vec3& B, const Vec3& C, const Vec3& double_area_normal, const Vec3& q) {
  const Vec3 a = A - q, b = B - q, c = C - q;
  const double la = norm(a), lb = norm(b), lc = norm(c);
  const double det = dot(a, double_area_normal);
  const double denominator = la * lb * lc + dot(a, b) * lc + dot(b, c) * la + dot(c, a) * lb;
  return 2.0 * std::atan2(det, denominator);
}

// Row and column of the 6 stored entries of a symmetric 3×3 matrix: 00 01 02 11 12 22.
constexpr std::size_t kSymmetricRow[6] = {0, 0, 0, 1, 1, 2};
constexpr std::size_t kSymmetricColumn[6] = {0, 1, 2, 1, 2, 2};
constexpr std::size_t kSymmetricIndex[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};

// Slot of the monomial ρ_i ρ_j ρ_k among x³ x²y x²z xy² xyz xz² y³ y²z yz² z³.
std::size_t cubic_monomial(std::size_t i, std::size_t j, std::size_t k) {
  std::size_t e[3] = {i, j, k};
  std::sort(e, e + 3);
  constexpr std::size_t kSlot[3][3][3] = {
      {{0, 1, 2}, {0, 3, 4}, {0, 0, 5}}, {{0, 0, 0}, {0, 6, 7}, {0, 0, 8}}, {{0, 0, 0}, {0, 0, 0}, {0, 0, 9}}};
  return kSlot[e[0]][e[1]][e[2]];
}

bool is_zero(const Vec3& v) { return v[0] == 0.0 && v[1] == 0.0 && v[2] == 0.0; }

// Checks indices and coordinates once, so the evaluators can index without bounds checks.
void validate_mesh(const TriangleMesh& mesh, const char* who) {
  if (mesh.triangles.empty()) {
    throw InputError(std::string(who) + ": the mesh has no triangles (" + std::to_string(mesh.vertices.size()) +
                     " vertices); load or build a surface before asking for its winding number");
  }
  const auto vertex_count = mesh.vertices.size();
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (int corner : mesh.triangles[t]) {
      if (corner < 0 || static_cast<std::size_t>(corner) >= vertex_count) {
        throw InputError(std::string(who) + ": triangle " + std::to_string(t) + " has vertex index " + std::to_string(corner) +
                         " outside [0, " + std::to_string(vertex_count) + ")");
      }
      if (!all_finite(mesh.vertices[static_cast<std::size_t>(corner)])) {
        throw InputError(std::string(who) + ": vertex " + std::to_string(corner) + " of triangle " + std::to_string(t) +
                         " has a non-finite coordinate");
      }
    }
  }
}

const Vec3& corner(const TriangleMesh& mesh, const std::array<int, 3>& tri, int k) {
  return mesh.vertices[static_cast<std::size_t>(tri[static_cast<std::size_t>(k)])];
}

}  // namespace

WindingNumber::WindingNumber(const TriangleMesh& mesh, WindingNumberOptions options) : options_(options) {
  if (!(options.beta > 1.0)) {
    throw ParameterError("WindingNumber: beta = " + std::to_string(options.beta) +
                         " must be > 1 (the far-field expansion diverges inside the node radius); "
                         "the default is 2");
  }
  if (options.leaf_size < 1) {
    throw ParameterError("WindingNumber: leaf_size = " + std::to_string(options.leaf_size) + " must be >= 1; the default is 8");
  }
  if (options.expansion_order < 1 || options.expansion_order > 3) {
    throw ParameterError("WindingNumber: expansion_order = " + std::to_string(options.expansion_order) +
                         " must be 1 (dipole), 2 or 3; the default is 3");
  }
  validate_mesh(mesh, "WindingNumber");

  // Step 1: keep the non-degenerate triangles, with their centroids as split keys.
  std::vector<Triangle> kept;
  std::vector<Vec3> centroids;
  kept.reserve(mesh.triangles.size());
  centroids.reserve(mesh.triangles.size());
  for (const auto& tri : mesh.triangles) {
    const Vec3& a = corner(mesh, tri, 0);
    const Vec3& b = corner(mesh, tri, 1);
    const Vec3& c = corner(mesh, tri, 2);
    const Vec3 n = cross(b - a, c - a);
    if (is_zero(n)) continue;
    kept.push_back({a, b, c, n});
    centroids.push_back((1.0 / 3.0) * (a + b + c));
  }
  if (kept.empty()) return;  // every triangle has zero area: w = 0 everywhere

  // Step 2: build the hierarchy over a permutation, then store the triangles in tree order so
  // each leaf reads a contiguous block.
  std::vector<int> order(kept.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  triangles_ = kept;  // build() reads corners through `order` from triangles_ (original order)
  nodes_.reserve(2 * kept.size() / static_cast<std::size_t>(options.leaf_size) + 1);
  build(order, centroids, 0, static_cast<int>(order.size()), 0);
  for (std::size_t i = 0; i < order.size(); ++i) triangles_[i] = kept[static_cast<std::size_t>(order[i])];
}

int WindingNumber::build(std::vector<int>& order, const std::vector<Vec3>& centroids, int begin, int end, int depth) {
  // Unreachable for int-sized meshes (see kStackCapacity); guards the fixed traversal stack.
  if (depth + 2 > kStackCapacity) throw std::logic_error("WindingNumber: tree deeper than the query stack");
  const int index = static_cast<int>(nodes_.size());
  nodes_.emplace_back();

  // Moments of the node, summed in a fixed order (the permutation is deterministic).
  Vec3 weighted{0.0, 0.0, 0.0};
  double area = 0.0;
  Vec3 normal_sum{0.0, 0.0, 0.0};
  for (int i = begin; i < end; ++i) {
    const auto t = static_cast<std::size_t>(order[static_cast<std::size_t>(i)]);
    const double triangle_area = 0.5 * norm(triangles_[t].double_area_normal);
    weighted = weighted + triangle_area * centroids[t];
    area += triangle_area;
    normal_sum = normal_sum + 0.5 * triangles_[t].double_area_normal;
  }
  const Vec3 centroid = (1.0 / area) * weighted;
  double radius_squared = 0.0;
  std::array<double, 9> moment{};
  std::array<double, 18> third{};
  for (int i = begin; i < end; ++i) {
    const auto t = static_cast<std::size_t>(order[static_cast<std::size_t>(i)]);
    const Triangle& tri = triangles_[t];
    radius_squared =
        std::max({radius_squared, squared_norm(tri.a - centroid), squared_norm(tri.b - centroid), squared_norm(tri.c - centroid)});
    const Vec3 offset = centroids[t] - centroid;
    for (std::size_t r = 0; r < 3; ++r) {
      for (std::size_t s = 0; s < 3; ++s) moment[3 * r + s] += 0.5 * tri.double_area_normal[r] * offset[s];
    }
    // (1/A) ∫_t (x − c̄)(x − c̄)ᵀ dA = o oᵀ + (1/12) Σ_corners (v − c_t)(v − c_t)ᵀ, o = c_t − c̄.
    const Vec3 corners[3] = {tri.a - centroids[t], tri.b - centroids[t], tri.c - centroids[t]};
    std::array<double, 6> second{};
    for (std::size_t p = 0; p < 6; ++p) {
      const std::size_t j = kSymmetricRow[p], k = kSymmetricColumn[p];
      second[p] =
          offset[j] * offset[k] + (corners[0][j] * corners[0][k] + corners[1][j] * corners[1][k] + corners[2][j] * corners[2][k]) / 12.0;
    }
    for (std::size_t r = 0; r < 3; ++r) {
      for (std::size_t p = 0; p < 6; ++p) third[6 * r + p] += 0.5 * tri.double_area_normal[r] * second[p];
    }
  }
  {
    Node& node = nodes_[static_cast<std::size_t>(index)];
    node.centroid = centroid;
    const double far = options_.beta * std::sqrt(radius_squared);
    node.far_distance_squared = far * far;  // +inf for beta = +inf: never approximated
    node.normal_sum = normal_sum;
    node.second_moment = moment;
    // Only two contractions of T_ijk enter the third-order term (see operator()): the vector
    // Σ_i (2 T_iik + T_kii) and the cubic form T(ρ, ρ, ρ), stored by its 10 monomial coefficients.
    auto full = [&](std::size_t i, std::size_t j, std::size_t k) { return third[6 * i + kSymmetricIndex[j][k]]; };
    for (std::size_t k = 0; k < 3; ++k) {
      double sum = 0.0;
      for (std::size_t i = 0; i < 3; ++i) sum += 2.0 * full(i, i, k) + full(k, i, i);
      node.third_linear[k] = sum;
    }
    node.third_cubic = {};
    for (std::size_t i = 0; i < 3; ++i) {
      for (std::size_t j = 0; j < 3; ++j) {
        for (std::size_t k = 0; k < 3; ++k) node.third_cubic[cubic_monomial(i, j, k)] += full(i, j, k);
      }
    }
    node.begin = begin;
    node.end = end;
  }
  if (end - begin <= options_.leaf_size) return index;

  // Median split on the longest axis of the centroid box; ties broken by triangle number so the
  // partition (and everything downstream) is fully determined by the input.
  Vec3 low = centroids[static_cast<std::size_t>(order[static_cast<std::size_t>(begin)])];
  Vec3 high = low;
  for (int i = begin; i < end; ++i) {
    const Vec3& p = centroids[static_cast<std::size_t>(order[static_cast<std::size_t>(i)])];
    for (std::size_t k = 0; k < 3; ++k) {
      low[k] = std::min(low[k], p[k]);
      high[k] = std::max(high[k], p[k]);
    }
  }
  std::size_t axis = 0;
  for (std::size_t k = 1; k < 3; ++k) {
    if (high[k] - low[k] > high[axis] - low[axis]) axis = k;
  }
  const int middle = begin + (end - begin) / 2;
  std::nth_element(order.begin() + begin, order.begin() + middle, order.begin() + end, [&](int x, int y) {
    const double cx = centroids[static_cast<std::size_t>(x)][axis];
    const double cy = centroids[static_cast<std::size_t>(y)][axis];
    return cx < cy || (cx == cy && x < y);
  });
  build(order, centroids, begin, middle, depth + 1);
  const int right = build(order, centroids, middle, end, depth + 1);
  nodes_[static_cast<std::size_t>(index)].right = right;
  return index;
}

double WindingNumber::operator()(const Vec3& q) const {
  if (nodes_.empty()) return 0.0;
  const bool second_order = options_.expansion_order >= 2;
  const bool third_order = options_.expansion_order >= 3;
  double omega = 0.0;  // Σ of (approximate) solid angles, steradians
  std::array<int, kStackCapacity> stack{};
  int top = 0;
  stack[static_cast<std::size_t>(top++)] = 0;
  while (top > 0) {
    const Node& node = nodes_[static_cast<std::size_t>(stack[static_cast<std::size_t>(--top)])];
    const Vec3 d = node.centroid - q;
    const double d2 = squared_norm(d);
    if (d2 > node.far_distance_squared) {
      // Far field: Taylor expansion of the solid-angle kernel f(x)·n, f(x) = (x − q)/|x − q|³, about
      // x = c̄ (Barill et al. 2018, multipole expansion): Ω ≈ N·f + M:∇f + ½ T⋮∇∇f, evaluated at ρ = d = c̄ − q.
      const double inverse_d = 1.0 / std::sqrt(d2);
      const double inverse_d3 = inverse_d * inverse_d * inverse_d;
      double term = dot(d, node.normal_sum) * inverse_d3;
      if (second_order) {
        const auto& m = node.second_moment;
        const double trace = m[0] + m[4] + m[8];
        const Vec3 md{m[0] * d[0] + m[1] * d[1] + m[2] * d[2], m[3] * d[0] + m[4] * d[1] + m[5] * d[2],
                      m[6] * d[0] + m[7] * d[1] + m[8] * d[2]};
        term += trace * inverse_d3 - 3.0 * dot(d, md) * inverse_d3 * inverse_d * inverse_d;
      }
      if (third_order) {
        // ½ T_ijk ∂_j∂_k f_i with f = ρ/|ρ|³ at ρ = d:
        // ∂_j∂_k f_i = −3 (δ_ij ρ_k + δ_ik ρ_j + δ_jk ρ_i)/|ρ|⁵ + 15 ρ_i ρ_j ρ_k/|ρ|⁷.
        const auto& c = node.third_cubic;
        const double x = d[0], y = d[1], z = d[2];
        const double cubic = x * (x * (c[0] * x + c[1] * y + c[2] * z) + y * (c[3] * y + c[4] * z) + c[5] * z * z) +
                             y * y * (c[6] * y + c[7] * z) + z * z * (c[8] * y + c[9] * z);
        const double linear = dot(node.third_linear, d);
        const double inverse_d5 = inverse_d3 * inverse_d * inverse_d;
        term += 0.5 * (-3.0 * linear * inverse_d5 + 15.0 * cubic * inverse_d5 * inverse_d * inverse_d);
      }
      omega += term;
    } else if (node.right < 0) {
      for (int t = node.begin; t < node.end; ++t) {
        const Triangle& tri = triangles_[static_cast<std::size_t>(t)];
        omega += solid_angle(tri.a, tri.b, tri.c, tri.double_area_normal, q);
      }
    } else {
      // Left child is visited first; it is the next node in memory.
      const int self = static_cast<int>(&node - nodes_.data());
      stack[static_cast<std::size_t>(top++)] = node.right;
      stack[static_cast<std::size_t>(top++)] = self + 1;
    }
  }
  return omega * kInverseFourPi;
}

double winding_number_brute_force(const TriangleMesh& mesh, const Vec3& q) {
  validate_mesh(mesh, "winding_number_brute_force");
  double omega = 0.0;
  for (const auto& tri : mesh.triangles) {
    const Vec3& a = corner(mesh, tri, 0);
    const Vec3& b = corner(mesh, tri, 1);
    const Vec3& c = corner(mesh, tri, 2);
    const Vec3 n = cross(b - a, c - a);
    if (is_zero(n)) continue;  // det = 0 but the denominator may be < 0, which would give 2π
    omega += solid_angle(a, b, c, n, q);
  }
  return omega * kInverseFourPi;
}

std::vector<int> buried_triangles(const TriangleMesh& mesh, const WindingNumber& winding) {
  // The step off the face: small against the part, large against round-off of w near the face
  // (w jumps by 1 across the face itself, which the step must clear).
  const double step = 1e-5 * bounding_box(mesh).diagonal();
  std::vector<char> buried(mesh.triangles.size(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mesh.triangles.size(), 256), [&](const auto& range) {
    for (std::size_t t = range.begin(); t != range.end(); ++t) {
      const Vec3 an = triangle_area_normal(mesh, static_cast<int>(t));
      const double len = norm(an);
      if (!(len > 0.0)) continue;
      const Vec3 n = (1.0 / len) * an;
      const auto& tri = mesh.triangles[t];
      const Vec3 c = triangle_centroid(mesh, static_cast<int>(t));
      // The centroid and the corners pulled 5% towards it, on both sides: all inside.
      bool all = winding(c + step * n) > 0.5 && winding(c - step * n) > 0.5;
      for (int k = 0; k < 3 && all; ++k) {
        const Vec3 q = c + 0.95 * (mesh.vertices[static_cast<std::size_t>(tri[static_cast<std::size_t>(k)])] - c);
        all = winding(q + step * n) > 0.5 && winding(q - step * n) > 0.5;
      }
      buried[t] = all ? 1 : 0;
    }
  });
  std::vector<int> out;
  for (std::size_t t = 0; t < buried.size(); ++t)
    if (buried[t]) out.push_back(static_cast<int>(t));
  return out;
}

}  // namespace nlgeo
