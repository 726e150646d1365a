// The discrete nonlocal diffusion operator on a set of grid points (paper eq. 2 and 18):
//   (L u)_i = Σ_j ψ_ij w_{j−i} (V_j / h^d) (u_j − u_i),  ψ_ij = κ_i + κ_j,
// over the neighbours j of i that are themselves points (Ω ∩ B_δ(x_i): the volume constraint),
// with the shared stencil weights w_o (nonlocal/stencil) and the point volumes V_j (h^d for full
// cells, so the factor is 1 there). V_i (L u)_i = Σ_j ψ_ij w V_i V_j / h^d (u_j − u_i) is
// antisymmetric in (i, j), so Σ_i V_i (L u)_i = 0 to round-off for any volumes: the discrete
// nonlocal divergence theorem (docs/design.md section 6, "Symmetric form").
//
// Matrix-free storage. Points are sorted linear indices (x fastest), so the points of one grid
// line in x are consecutive array entries. The stencil's offsets are grouped into lines (one per
// distinct (o_y, o_z), each a range lo ≤ o_x ≤ hi). A run is a stretch of consecutive points of
// one grid line (at most 128), either all interior (every node the stencil's lines cover is a
// point of full volume) or all not; for each stencil line it stores the segments of points that
// its rows reach on the neighbouring grid line (window offset, length, first array index): one per
// line for an interior run, so interior rows store no neighbour indices and the whole operator a
// few tens of bytes per point (CSR: about 16 per neighbour). apply() sums the whole stencil for
// the rows of a run side by side (vectorised across rows; AVX2 where the processor has it, with
// the same bits), reading interior runs' neighbours straight from u and the other runs' from a
// small zero-padded gather of their neighbour lines (an absent neighbour reads 0: the volume
// constraint). The diagonal, which holds each row's own terms, is stored per point.
//
// Summation order: every row sums its stencil columns (t in column order) into four partial sums
// over t mod 4, combined as (a0 + a1) + (a2 + a3), then adds d_i u_i; the order is fixed at
// construction, so results are bitwise identical for any thread count.
#pragma once

#include <Eigen/SparseCore>
#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include <nlgeo/geometry/uniform_grid.hpp>
#include <nlgeo/nonlocal/stencil.hpp>

namespace nlgeo {

/// Points of the discretisation: the active nodes of a grid, each with its volume V_i.
struct PointSet {
  /// The points' grid nodes (sorted linear indices of the grid, x fastest).
  ActiveSet nodes;
  /// V_i, world units^d (h^d for full cells; a cut cell may have less). One per node, > 0.
  std::vector<double> volume;
  /// Number of points.
  std::size_t size() const { return nodes.size(); }
};

/// The nodes of `grid` where s(x) < 0 (cell centres inside Ω), each with volume h^d.
/// @throw ParameterError when no node lies inside (h larger than the part).
PointSet points_inside(const UniformGrid& grid, const std::function<double(const Vec3&)>& signed_distance);

/// Row-major CSR matrix with 64-bit indices: the assembled form of StencilOperator.
using SparseRowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor, std::int64_t>;

/// y = A x, rows in parallel (TBB), each row summed in column order: the result does not depend
/// on the thread count. Eigen's own product is serial without OpenMP; this one reads the same
/// arrays.
/// @param a the matrix A, compressed (makeCompressed()).
/// @param x size A.cols().
/// @param y receives A x; resized to A.rows() (must not be the same vector as x).
/// @throw ParameterError when x has the wrong size or A is not compressed.
void multiply(const SparseRowMatrix& a, const std::vector<double>& x, std::vector<double>& y);

/// A neighbour pair the operator leaves out (docs/design.md section 6, "Line of sight"): row i
/// does not read point j though j is within its horizon, because the segment between them
/// leaves Ω (a gap of the outside, a re-entrant corner). `offset` is the index in
/// Stencil::offsets of node(j) − node(i).
struct CutPair {
  /// @var row
  /// Point index i of the row that does not read `column`.
  /// @var column
  /// Point index j of the neighbour it does not read.
  /// @var offset
  /// Index in Stencil::offsets of node(j) − node(i).
  std::int32_t row = 0, column = 0, offset = 0;
  /// Orders by (row, column), the order cut lists are sorted and searched in; `offset` is not compared.
  friend bool operator<(const CutPair& a, const CutPair& b) { return a.row < b.row || (a.row == b.row && a.column < b.column); }
};

/// Options of StencilOperator.
struct StencilOperatorOptions {
  /// κ_i per point (aligned with the points), or empty for κ ≡ 1 (ψ = 2). Must be finite and
  /// positive unless `allow_zero_kappa`.
  std::vector<double> kappa;
  /// Accept κ_i = 0 (then κ ≥ 0 with at least one positive value). For the diffuse-domain method,
  /// where ψ = φ_i + φ_j and the phase field φ vanishes outside Ω: rows and pairs with ψ = 0 keep
  /// their (zero) entries, so a row's diagonal may be 0 (Jacobi preconditioning must allow it).
  bool allow_zero_kappa = false;
  /// Pairs to leave out, sorted (operator<), each with its mirror (j, i): the operator stays
  /// symmetric in the V inner product. Empty: every neighbour within the horizon interacts.
  std::vector<CutPair> cut;
};

/// L_δ on a point set. Built once (run tables), applied many times; apply is thread-safe.
class StencilOperator {
 public:
  /// @param points  the points (their grid's spacing and dimension must match the stencil's), with
  ///                one volume V_i > 0 per point
  /// @param stencil interior stencil (offsets within δ, weights, moment correction)
  /// @param kappa   κ_i > 0 per point, or empty for κ ≡ 1
  /// @throw ParameterError on a spacing/dimension mismatch, a non-positive κ or volume, or sizes
  ///        that do not match the points.
  StencilOperator(const PointSet& points, const Stencil& stencil, std::vector<double> kappa = {});

  /// As above with options (κ ≥ 0 allowed through `options.allow_zero_kappa`).
  /// @throw ParameterError as above; with allow_zero_kappa, for a negative κ or κ ≡ 0.
  StencilOperator(const PointSet& points, const Stencil& stencil, StencilOperatorOptions options);

  /// out = L u (out is resized; it must not be u). Every row's sum runs in a fixed order decided
  /// at construction: results do not depend on the thread count. u has one value per point.
  /// @throw ParameterError when u has the wrong size or out is u.
  void apply(const std::vector<double>& u, std::vector<double>& out) const;
  /// Rows first .. last − 1 of L u into the same entries of out (out is resized to one value per
  /// point; its other entries are left as they were), with the same bits as apply. The rows read
  /// u only within their horizon: a process that owns a slab of z-planes needs u on its slab and
  /// the planes within δ of it. first and last must each begin a grid line (or be the point count).
  /// @throw ParameterError as apply, or when a bound does not begin a grid line.
  void apply_rows(const std::vector<double>& u, std::vector<double>& out, std::size_t first, std::size_t last) const;

  /// The weighted second moments of each row's neighbourhood, M_i(a) = Σ_j a_j w_{j−i} (V_j/h^d)
  /// Δx Δxᵀ with Δx = x_j − x_i (the geometric weights: κ is not read), as the six components
  /// xx, xy, xz, yy, yz, zz, each one value per point (units of a). One sweep over the
  /// neighbours, summed in column order: results do not depend on the thread count. The
  /// tangential moment correction reads it (a row's moment along its surface's tangents).
  /// @param a      the weights a_j, one per point (all 1 for the purely geometric moments)
  /// @param wanted per point, non-zero where the moments are needed (rows in a block of four
  ///               without one are left 0), or empty for every row
  /// @param out    the six components, resized (its storage reused across calls)
  /// @throw ParameterError when a or wanted has the wrong size.
  void second_moments(const std::vector<double>& a, const std::vector<std::uint8_t>& wanted, std::array<std::vector<double>, 6>& out) const;

  /// Σ_i V_i (L u)_i, which is zero to round-off because ψ_ij w_{j−i} V_i V_j is symmetric.
  double mass_of_apply(const std::vector<double>& u) const;

  /// The same operator as an assembled sparse matrix (row-major CSR, columns ascending, the
  /// diagonal −Σ_j a_ij in place, a_ij = ψ_ij w_{j−i} V_j/h^d): (A u)_i equals apply(u)_i to
  /// round-off. A itself is symmetric only when all volumes are equal; diag(V) A is symmetric
  /// (exactly, for uniform volumes: ψ and the stencil weights are symmetric bit for bit). Built
  /// straight from the run tables, no triplets.
  SparseRowMatrix assemble() const;

  /// As assemble(), into `a`, reusing its storage when it already has room for this operator's
  /// non-zeros (repeated assembly then allocates nothing).
  void assemble(SparseRowMatrix& a) const;

  /// The diagonal of L, d_i = −Σ_j ψ_ij w_{j−i} V_j/h^d (≤ 0 for non-negative kernels), one per
  /// point: a Jacobi preconditioner. Equals the diagonal of assemble() bit for bit.
  const std::vector<double>& diagonal() const { return diagonal_; }

  /// max_i (|d_i| + Σ_{j≠i} |a_ij|), a Gershgorin bound of the spectrum of −L (= max_i 2|d_i| for
  /// non-negative kernels), units 1/length² × κ: explicit Euler is stable for dt ≤ 2 / bound.
  /// L is similar to the symmetric diag(V)^{1/2} L diag(V)^{−1/2}, so its spectrum is real.
  double row_sum_bound() const { return row_sum_bound_; }

  /// Number of (i, j) neighbour pairs (off-diagonal entries of the assembled form; the cut pairs
  /// are stored there as zeros but not counted).
  std::int64_t neighbour_count() const { return neighbour_count_; }
  /// The pairs left out (StencilOperatorOptions::cut), each direction counted.
  std::size_t cut_count() const { return cut_.size(); }
  /// Rows identical to the free-space stencil: every node of the stencil's lines (each a range of
  /// o_x, the point itself included) is a point of full volume h^d. These rows store no
  /// neighbour indices.
  std::int64_t interior_rows() const { return interior_rows_; }
  /// Number of runs (stretches of consecutive points on one grid line, at most 128 points each).
  std::int64_t run_count() const { return static_cast<std::int64_t>(runs_.size()); }
  /// Bytes the operator holds (its copy of the points, κ, volume factors, diagonal, run tables),
  /// excluding the vectors it is applied to. Divide by points().size() for bytes per point.
  std::size_t storage_bytes() const;
  /// The operator's own copy of the points it was built on.
  const PointSet& points() const { return points_; }

 private:
  /// One line of the stencil: the offsets (o_x, oy, oz) with lo ≤ o_x ≤ hi.
  struct Line {
    int oy = 0, oz = 0, lo = 0, hi = 0;
  };
  struct Run {
    std::int32_t first = 0;   ///< array index of the run's first point
    std::int32_t length = 0;  ///< points in the run (consecutive array entries, consecutive x)
    /// 1 when every row is interior: then each stencil line has one segment covering its whole
    /// window, and apply() reads the neighbours straight from u.
    std::int32_t interior = 0;
    /// Rows first + uniform_begin .. first + uniform_end − 1 (of an interior run, with variable
    /// κ) see only their own κ on their whole window: apply() reads no κ_j for them.
    std::int32_t uniform_begin = 0, uniform_end = 0;
  };
  /// A row's kind while the runs are cut (StretchWindow::interior).
  static constexpr std::uint8_t kGathered = 0, kInPlace = 1, kInPlaceUniform = 2;
  /// Points first .. first + length − 1 of a neighbouring grid line, at window entries offset ..
  /// (window entry e of stencil line l of a run starting at grid x0 is the node at x0 + lo_l + e).
  struct Segment {
    std::int32_t offset = 0, length = 0, first = 0;
  };
  /// Runs longer than this are split (at fixed places), so a run's buffer stays in L1.
  static constexpr std::int32_t kMaxRun = 128;

  struct BlockResult;
  struct StretchWindow;
  /// Diagonal and absolute row sum of an interior row with κ ≡ 1.
  struct InteriorRow {
    double diagonal = 0.0, abs_sum = 0.0;
  };
  /// The run tables, in the stages below.
  void build();
  /// The stencil in column order (lines_, column_*, gather_offset_).
  InteriorRow build_columns();
  /// A stretch's window and which of its rows are interior.
  void fill_window(StretchWindow& w) const;
  /// Whether every node of interior row k's window has the row's own κ.
  bool uniform_window(const StretchWindow& w, std::int32_t k) const;
  /// Each row's diagonal, absolute row sum and neighbour count.
  void row_sums(const StretchWindow& w, InteriorRow full, BlockResult& out);
  /// The stretch cut into runs with their segments.
  void cut_runs(const StretchWindow& w, BlockResult& out) const;
  /// The blocks' runs and counts, in block order.
  void join_blocks(std::vector<BlockResult>& results);
  /// a_ij for the neighbour j of i through stencil offset o.
  double coefficient(std::size_t i, std::size_t j, std::size_t o) const;
  /// Window layout of a run of `length` rows: start of each stencil line's window in the buffer;
  /// returns the buffer size.
  std::size_t window_starts(std::int32_t length, std::size_t* start) const;
  /// The array index of every window entry of run r (−1 where the node is not a point).
  void window_indices(std::size_t r, const std::size_t* start, std::size_t size, std::int32_t* index) const;
  /// Takes the cut pairs out of the diagonal and the counts (after build).
  void cut_pairs(std::vector<CutPair> cut);
  /// The cut pairs of rows first .. last − 1: [begin, end) of cut_.
  std::pair<std::size_t, std::size_t> cuts_of(std::size_t first, std::size_t last) const;
  template <bool Variable, bool Volumes>
  void apply_runs(const std::vector<double>& u, std::vector<double>& out, std::size_t run_begin, std::size_t run_end) const;

  PointSet points_;
  Stencil stencil_;
  std::vector<double> kappa_;
  /// V_j / h^d per point, or empty when every volume is h^d (the factor is then 1).
  std::vector<double> volume_factor_;
  std::vector<double> diagonal_;
  double row_sum_bound_ = 0.0;

  // The stencil in column order: lines in (oz, oy) order, o_x ascending within a line.
  std::vector<Line> lines_;
  std::vector<std::int32_t> column_offset_;  // index into stencil_.offsets
  std::vector<std::int32_t> column_line_;
  std::vector<std::int32_t> column_shift_;   // o_x − lo of its line
  std::vector<double> column_weight_;        // the kernel weight of apply: 2 w_o for κ ≡ 1, else w_o
  std::vector<double> unit_weight_;          // 2 w_o, for the uniform-κ rows of a variable-κ operator
  std::size_t stride_ = 0;                   // gather buffer: stencil line l's window starts at l × stride_
  std::vector<std::int32_t> gather_offset_;  // column t's entry for a run's first row in the gather buffer

  std::vector<CutPair> cut_;       // sorted by row, then column
  std::vector<double> cut_value_;  // a_ij of each cut pair
  std::vector<Run> runs_;
  std::vector<std::int32_t> segment_begin_;  // run r, line l: segments_[segment_begin_[r L + l] .. segment_begin_[r L + l + 1])
  std::vector<Segment> segments_;
  std::int64_t neighbour_count_ = 0;
  std::int64_t interior_rows_ = 0;
};

}  // namespace nlgeo
