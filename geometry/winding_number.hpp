// Generalised winding number of a triangle mesh: a robust inside/outside test that still works when
// the mesh is not watertight (holes, scans, polygon soup, duplicated vertices).
//
// w(q) = (1/4π) Σ_t Ω_t(q), where Ω_t is the signed solid angle of triangle t seen from q
// (Jacobson, Kavan & Sorkine-Hornung, "Robust inside-outside segmentation using generalized
// winding numbers", SIGGRAPH 2013). For a closed outward-oriented mesh w is exactly 1 inside
// and 0 outside; for an open mesh it varies smoothly and thresholding at 1/2 gives the natural
// inside. `WindingNumber` evaluates it hierarchically in about O(log N) per query (Barill, Dickson,
// Schmidt, Levin & Jacobson, "Fast winding numbers for soups and clouds", SIGGRAPH 2018);
// `winding_number_brute_force` is the exact O(N) sum and serves as the oracle.
//
// Typical use: build once, then query the sign at many grid points from many threads.
//
//   const nlgeo::WindingNumber w(mesh);
//   bool in = w.inside({0.1, 0.2, 0.3});
#pragma once

#include <array>
#include <vector>

#include <nlgeo/geometry/triangle_mesh.hpp>
#include <nlgeo/geometry/vec3.hpp>

namespace nlgeo {

/// Accuracy/speed controls of the hierarchical evaluation.
struct WindingNumberOptions {
  /// Far-field acceptance ratio β (dimensionless, > 1; default 2). A tree node whose triangles lie
  /// within radius r of their area-weighted centroid c̄ is replaced by its multipole expansion when
  /// |q − c̄| > β r; otherwise its children are visited. Larger β is slower and more accurate;
  /// β = +infinity never approximates and reproduces the exact sum up to rounding.
  double beta = 2.0;
  /// Maximum number of triangles in a tree leaf (>= 1; default 8). Leaves use exact solid angles.
  int leaf_size = 8;
  /// Order of the far-field Taylor expansion of the solid-angle kernel about c̄ (1, 2 or 3; default
  /// 3, as in Barill et al. 2018). 1 is the dipole term (c̄ − q)·N / |c̄ − q|³ alone;
  /// 2 adds the gradient term (9 numbers per node), 3 the Hessian term (13 more). On curved closed
  /// meshes at β = 2 orders 1 and 2 leave a bias of ~2·10⁻² near the surface; order 3 cuts it ~10×.
  int expansion_order = 3;
};

/// Hierarchical ("fast") generalised winding number of one triangle mesh.
///
/// The constructor copies the triangle corners it needs into a bounding-volume hierarchy (median
/// split on the longest axis of the triangle centroids), so the mesh may be destroyed afterwards.
/// The object is immutable: queries are const, allocate nothing and are safe from any number of
/// threads. The tree and every value depend only on the mesh and the options (not on thread count or
/// query order). Zero-area triangles (area normal exactly zero) are dropped; they contribute 0.
class WindingNumber {
 public:
  /// Builds the tree over `mesh.triangles` (\#T by 3 indices into `mesh.vertices`, world space).
  /// `triangle_region` and `region_names` are ignored.
  /// @throw InputError if the mesh has no triangles, a corner index is outside
  ///        [0, \#vertices), or a referenced vertex has a non-finite coordinate.
  /// @throw ParameterError if options.beta is not > 1 (NaN included), options.leaf_size < 1, or
  ///        options.expansion_order is not 1, 2 or 3.
  explicit WindingNumber(const TriangleMesh& mesh, WindingNumberOptions options = {});

  /// Approximate winding number at world-space point q (dimensionless; 1 inside and 0 outside a
  /// closed outward-oriented mesh). The error relative to the exact sum is controlled by
  /// options.beta and options.expansion_order. Finite for every finite q, including q on the surface
  /// or exactly at a vertex (there the value is some finite number, not a meaningful one).
  double operator()(const Vec3& q) const;

  /// True when the winding number at world-space point q exceeds 1/2.
  bool inside(const Vec3& q) const { return (*this)(q) > 0.5; }

  /// Options the tree was built with.
  const WindingNumberOptions& options() const { return options_; }

 private:
  /// One non-degenerate triangle in tree order.
  struct Triangle {
    Vec3 a, b, c;
    /// (b − a) × (c − a): twice the area-weighted normal.
    Vec3 double_area_normal;
  };
  /// One tree node; leaves have right == -1.
  struct Node {
    /// Area-weighted centroid c̄ of the node's triangles, world space.
    Vec3 centroid;
    /// (β r)², r = max distance from c̄ to a corner of the node's triangles (world units²).
    double far_distance_squared = 0.0;
    /// N = Σ_t ½ (b − a) × (c − a), world units².
    Vec3 normal_sum;
    /// Second-order moment M_ij = Σ_t N_t,i (c_t − c̄)_j, world units³ (row-major).
    std::array<double, 9> second_moment{};
    /// Contractions of the third-order moment T_ijk = Σ_t N_t,i (1/A_t) ∫_t (x − c̄)_j (x − c̄)_k dA
    /// (world units⁴): Σ_i (2 T_iik + T_kii), and the coefficients of the cubic T(ρ, ρ, ρ) in the
    /// monomials x³ x²y x²z xy² xyz xz² y³ y²z yz² z³.
    Vec3 third_linear{0.0, 0.0, 0.0};
    std::array<double, 10> third_cubic{};
    /// Triangles [begin, end) in `triangles_`.
    int begin = 0;
    int end = 0;
    /// Right child index; the left child is the next node. -1 for a leaf.
    int right = -1;
  };

  /// Appends the subtree over order[begin, end) to nodes_ and returns its root index.
  int build(std::vector<int>& order, const std::vector<Vec3>& centroids, int begin, int end, int depth);

  WindingNumberOptions options_;
  std::vector<Triangle> triangles_;
  std::vector<Node> nodes_;
};

/// Exact generalised winding number at world-space point q: the O(\#T) sum of signed solid angles
/// (Van Oosterom & Strackee 1983) over `mesh.triangles`, divided by 4π. Zero-area triangles
/// contribute 0; the result is finite for every finite q, including q exactly at a vertex.
/// @throw InputError if the mesh has no triangles, a corner index is outside [0, \#vertices), or a
///        referenced vertex has a non-finite coordinate.
double winding_number_brute_force(const TriangleMesh& mesh, const Vec3& q);

}  // namespace nlgeo

namespace nlgeo {

/// Triangles buried inside the solid a self-intersecting (or overlapping) surface encloses: both
/// sides of the triangle, a small step off its centroid and off its corners (pulled 5% towards
/// the centroid) along its normal, have winding number above 1/2. Where two closed parts overlap, the faces of each inside the other are
/// such triangles; a distance to them is a distance to no boundary at all (the union's boundary is the rest), so a solve removes them.
/// Triangles that cross the other part (some corner outside it) are kept, as are zero-area ones.
///
/// @param mesh     the surface the winding number was built on (world space).
/// @param winding  WindingNumber(mesh).
/// @return indices of the buried triangles, ascending.
std::vector<int> buried_triangles(const TriangleMesh& mesh, const WindingNumber& winding);

}  // namespace nlgeo
