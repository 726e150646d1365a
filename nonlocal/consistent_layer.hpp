// The consistent boundary layer (docs/design.md section 6, "The consistent layer" and "Edges and
// corners"). A row the volume constraint truncates, or the tangential correction scales, loses
// flux: what its missing neighbours (and the missing parts of cut cells) would have contributed
// on the full grid, and what the scaling changed. The layer ζ_i is the flux of the signed
// distance s the row loses, so that ζ_i g carries the boundary data g = κ ∂u/∂n exactly where
// the operator lost it.
//
// Per neighbour j the loss is (κ_i + κ_j − ψ_ij V_j/h^d) w_j (s_j − s_i), and u_j − u_i ≈
// g (s_j − s_i)/κ̄_ij along the normal with κ̄ = (κ_i + κ_j)/2 (the flux g, not the gradient, is
// continuous in κ): so ζ_i = Σ_j (κ_i + κ_j − ψ_ij V_j/h^d) w_j (s_j − s_i)/κ̄_ij. A missing
// neighbour weighs 2 w_j whatever κ is, and a kept one a κ-weighted mean of the scaling: ζ stays
// as bounded as on a uniform part for any contrast of κ, so the Robin diagonal does not turn the
// system indefinite.
//
// Near an edge a row's horizon reaches past two faces with different normals and data; one
// closest point and one normal cannot say what its missing neighbours would have contributed.
// Each face f near row i has a smooth extension s_f (a plane, a cylinder), and the row loses the
// flux λ_f,i of it. Locally u ≈ Σ_f b_f s_f with ∇u · n_e = g_e / κ on every face e, so
// b = (N Nᵀ)⁻¹ g/κ (N the rows n_f) and the row loses Σ_e g_e ζ_e with ζ = (N Nᵀ)⁻¹ λ: one layer
// weight per face, each carrying its own face's data at its own foot point. With one face it is
// the consistent layer of s_f itself.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include <nlgeo/geometry/surface_query.hpp>
#include <nlgeo/geometry/uniform_grid.hpp>

namespace nlgeo {

struct System;
struct FaceTerm;

/// The faces of Γ within `reach` of each point, as seen from it (CSR over the points).
struct NearFaces {
  /// Size n + 1: point a's entries are begin[a] .. begin[a + 1] − 1 (all 0 when the field has no faces).
  std::vector<std::int64_t> begin;
  /// Per entry: the face index (0 ≤ face < DistanceField::face_count()).
  std::vector<int> face;
  /// Per entry: what the point sees of that face (DistanceField::faces_near).
  std::vector<FaceSample> sample;
  /// Number of faces near point a.
  std::size_t count(std::size_t a) const { return static_cast<std::size_t>(begin[a + 1] - begin[a]); }
  /// True when no point has a face near it.
  bool empty() const { return face.empty(); }
};

/// Faces within `reach` of every point of `nodes` whose |s| is within reach (none when the field
/// has no faces).
NearFaces near_faces(const DistanceField& field, const ActiveSet& nodes, const std::vector<double>& s, double reach);

/// The flux of v that row a loses, per unit κ (the file comment): v[j] at the points,
/// `outside(c, x)` at a full-grid neighbour c (world position x) that is not a point. A point the
/// row does not see (System::cut_pairs) is a missing neighbour too, with the value `across(j)`
/// (v as row a's side of Γ extends it there; `outside(c, x)` when empty).
double lost_flux(const System& sys, std::size_t a, const std::vector<double>& v,
                 const std::function<double(const Coord&, const Vec3&)>& outside, const std::function<double(std::size_t)>& across = {});

/// An orthonormal basis of the directions tangent to every face within `radius` of point a (the
/// complement of the span of their normals), or of the plane normal to `fallback` when no face is
/// that close. Returns how many vectors it wrote to `out` (d − rank, 0 at a corner).
int tangent_basis(const NearFaces& faces, std::size_t a, double radius, const Vec3& fallback, int dimension, Vec3 out[3]);

/// System::location of every point: the number of faces within `radius` (capped at 3), or 0/1 by
/// |s| when `faces` is empty.
std::vector<std::uint8_t> point_locations(const System& sys, const NearFaces& faces, double radius);

/// Replaces the consistent layer of every row near a face by its split ζ_f (see the file
/// comment): the point keeps the share of its nearest face in `layer`, `closest`, `normal` and
/// `region`; the other faces' shares become `face_terms`.
/// Row a in a part thinner than the horizon that no known faces split (a smooth limb, a fin): when
/// some of its missing neighbours lie well behind its own tangent plane (more than δ/2), they are
/// grouped by the normal of Γ where they are (`field` at their nodes) into sides, and the layer is
/// split over them as at the medial surface of faces (consistent_layer.cpp). Returns whether it
/// split (false: the row keeps the layer of s). `outside` as below.
/// The other sides' shares go to `terms` (as System::face_terms).
bool split_layer_by_side(System& sys, const DistanceField& field, std::size_t a,
                         const std::function<double(std::size_t, const Coord&, const Vec3&)>& outside, std::vector<FaceTerm>& terms);

/// Runs `row(a, terms)` for every point in parallel over fixed blocks and appends each block's
/// face terms to System::face_terms in block order (so in point order, for any thread count).
/// Rows may write their own entries of the system's per-point arrays.
void for_each_row_with_terms(System& sys, const std::function<void(std::size_t, std::vector<FaceTerm>&)>& row);

/// `outside(a, c, x)`: s at the node c (position x) that row a reads and that is no point.
void split_layer_by_face(System& sys, const DistanceField& field, const NearFaces& faces, double reach,
                         const std::function<double(std::size_t, const Coord&, const Vec3&)>& outside);

}  // namespace nlgeo
