// build_system's stages as calls of their own: which points, the operator, where each point lies
// (interior, face, edge, corner), the tangential moment correction, the boundary layer of the
// formulation and the nonlocal average. build_system (nonlocal/problem) is these six calls in
// order; a caller who wants to look at, time or test one stage calls them itself.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <vector>

#include <nlgeo/geometry/progress.hpp>
#include <nlgeo/geometry/surface_query.hpp>
#include <nlgeo/nonlocal/consistent_layer.hpp>
#include <nlgeo/nonlocal/problem.hpp>

namespace nlgeo {

/// Builds a System stage by stage; each stage must run once, in the order declared. `system()`
/// shows the state so far. The builder keeps copies of the domain and the spec; the distance
/// field the domain points to must outlive it.
class SystemBuilder {
 public:
  /// @throw ParameterError for the spec's problems build_system lists (h, δ, boundary data).
  /// `ranks` (an MPI run, 3D): a distributed build, each rank building the points of its slab of
  /// z-planes and the halo its rows read (System::part; docs/design.md section 10). Every rank
  /// must then run every stage; they exchange and reduce between them.
  /// `z_cuts` (ranks + 1 world z-values, estimate_z_cuts): where the slabs begin, when the caller
  /// cut something before the points exist (a mesh's distance band); empty: estimated here.
  SystemBuilder(const Domain& domain, const ProblemSpec& spec, ProgressFn progress = {}, std::shared_ptr<const Collective> ranks = nullptr,
                std::vector<double> z_cuts = {});

  /// The points (Ω, plus value collars, or the formulation's extended domain), with s, n, p,
  /// region, cut-cell volume and the fixed flags; the sizes checked against the part (h, δ, ε
  /// smaller than its inradius).
  void select_points();
  /// κ at each point (and φ_ε for DDM), the stencil and the matrix-free operator; where the
  /// tangential correction scales rows (vc formulations, consistent layer, d ≥ 2), the operator
  /// is built once by correct_tangential_moments instead, with the scaled coefficient.
  void build_operator();
  /// Each point's location (interior, face, edge, corner) and the faces near its row.
  void locate_points();
  /// vc formulations with the consistent layer: each row's coefficient scaled so that its
  /// tangential second moment is the interior's (layer_scale), and the operator built with it.
  /// Other formulations: layer_scale = 1.
  void correct_tangential_moments();
  /// The boundary layer ζ and the source weight of the formulation; the per-node geometry
  /// samples are released afterwards.
  void build_layer();
  /// vc-nonlocal: the averaging weights of the boundary data; nothing otherwise.
  void average_nonlocally();
  /// The finished system (after average_nonlocally); the builder is spent.
  System take();

  /// The system as built so far (for inspection between stages; take() moves it out).
  const System& system() const { return sys; }

 private:
  enum class Step {
    select_points,
    build_operator,
    locate_points,
    correct_tangential_moments,
    build_layer,
    average_nonlocally,
    done,
    taken
  };
  void advance(Step step, const char* name);
  void stage(const char* name);
  void start();
  void sample_points();
  /// The samples of a block of grid lines: its points' nodes and samples, and its nodes within
  /// reach of Ω that are not points with their s.
  struct SampledLines {
    std::vector<std::int64_t> nodes;
    std::vector<SurfacePoint> samples;
    std::vector<std::int64_t> outside_nodes;
    std::vector<double> outside_s;
  };
  /// Over the z-planes [planes.first, planes.second).
  std::vector<SampledLines> sample_lines(const std::function<bool(const SurfacePoint&)>& kept, double outside_reach,
                                         std::pair<int, int> planes) const;
  void join_samples(std::vector<SampledLines>& blocks);
  /// A distributed build: the slabs cut (System::part.plane_cuts), and the z-planes this rank
  /// samples, [first, second).
  std::pair<int, int> plan_slab(const std::function<bool(const SurfacePoint&)>& kept);
  /// A distributed build: the owned rows and the global numbering (System::part) from the points
  /// per plane; the point count checked over all ranks.
  void number_points(std::pair<int, int> window);
  /// Σ over the ranks of this rank's owned share (the value itself on one process).
  double owned_total(double value) const;
  bool any_rank(bool value) const;
  /// s at grid node c (world position x) that is not a point: sampled, or queried when beyond
  /// reach. `near`: where a node near c sits among outside_nodes (the search starts there).
  double outside_distance(const Coord& c, const Vec3& x, std::size_t near) const;
  void check_sizes();
  void make_stencil();
  void find_cut_pairs();
  int leaves_domain(const Vec3& xa, double sa, const Vec3& xb, double sb, std::size_t near, std::size_t near_outside,
                    std::int64_t& queries) const;
  std::vector<CutPair> shell_cuts(const std::vector<std::size_t>& shell) const;
  void make_operator();
  void scale_tangential_moments();
  std::vector<std::array<double, 6>> tangential_projectors(const std::vector<std::size_t>& shell,
                                                           std::vector<std::uint8_t>& scaled_row) const;
  /// Whether the tangential correction scales rows (and so builds the operator).
  bool scales_rows() const;
  void layer_per_formulation();
  void consistent_layer();
  void kernel_layer();
  void finish_layer();

  const Domain domain;
  const ProblemSpec spec;
  const ProgressFn progress;
  const std::shared_ptr<const Collective> ranks;  // a distributed build, or null
  const std::vector<double> z_cuts;               // its slabs in world z, or empty
  const int d;
  const double h, delta;
  double eps = 0.0;
  System sys;
  Step next_ = Step::select_points;
  std::chrono::steady_clock::time_point clock;
  /// The nodes within reach of the points that are not points, sorted, and their s, until the
  /// layer is built (the consistent layer reads them; no array per node of the box).
  std::vector<std::int64_t> outside_nodes;
  std::vector<double> outside_s;
  std::vector<double> phase;  // DDM: φ_ε per point
  bool split_by_face = false;
  double face_reach = 0.0;
  NearFaces faces;
};

}  // namespace nlgeo
