#include "apps/common/grid_fields.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <limits>

#include <nlgeo/geometry/boundary_layer.hpp>
#include <nlgeo/nonlocal/distributed.hpp>

#include "apps/common/planner.hpp"

namespace nlgeo::app {

DenseArray dense(const std::string& name, int components, std::vector<double> values, DenseArray::Kind kind) {
  DenseArray a;
  a.name = name;
  a.components = components;
  a.values = std::move(values);
  a.kind = kind;
  return a;
}

/// Geometry fields (sdf, normal, closest, region, phase, layer of a geometry-only scene) at every
/// node of `grid`, from one query each.
std::vector<DenseArray> geometry_arrays(const Scene& scene, const DistanceField& field, const UniformGrid& grid, bool with_layer) {
  const std::int64_t nodes = grid.node_count();
  const auto count = static_cast<std::size_t>(nodes);
  const bool sdf = wants(scene, "sdf"), normal = wants(scene, "normal"), closest = wants(scene, "closest"), region = wants(scene, "region"),
             phase = wants(scene, "phase"), layer = with_layer && wants(scene, "layer");
  if (!(sdf || normal || closest || region || phase || layer)) return {};
  std::vector<double> s(sdf || phase || layer ? count : 0), n(normal ? 3 * count : 0), p(closest ? 3 * count : 0), r(region ? count : 0);
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nodes, 4096), [&](const auto& range) {
    for (std::int64_t i = range.begin(); i != range.end(); ++i) {
      const SurfacePoint q = field.query(grid.position(grid.coord(i)));
      const auto a = static_cast<std::size_t>(i);
      if (!s.empty()) s[a] = q.s;
      for (std::size_t k = 0; k < 3; ++k) {
        if (normal) n[3 * a + k] = q.normal[k];
        if (closest) p[3 * a + k] = q.closest[k];
      }
      if (region) r[a] = q.region;
    }
  });
  const ProblemSpec& d = scene.spec;
  std::vector<DenseArray> out;
  if (layer) {
    BoundaryLayerOptions lo;
    lo.kernel = d.layer_kernel;
    lo.epsilon = d.epsilon;
    lo.sigma = d.sigma;
    std::vector<double> z(count);
    for (std::size_t a = 0; a < count; ++a) z[a] = boundary_layer(lo, s[a]);
    out.push_back(dense("layer", 1, std::move(z), DenseArray::Kind::Float32));
  }
  if (phase) {
    const PhaseField pf = d.phase;
    std::vector<double> v(count);
    for (std::size_t a = 0; a < count; ++a) v[a] = phase_field(pf, d.epsilon, s[a]);
    out.push_back(dense("phase", 1, std::move(v), DenseArray::Kind::Float32));
  }
  if (normal) out.push_back(dense("normal", 3, std::move(n), DenseArray::Kind::Float32));
  if (closest) out.push_back(dense("closest_point", 3, std::move(p)));
  if (region) out.push_back(dense("region", 1, std::move(r), DenseArray::Kind::Int32));
  if (sdf) out.push_back(dense("sdf", 1, std::move(s)));
  return out;
}

/// A per-point field scattered onto the grid, NaN at nodes that are not points.
std::vector<double> scatter(const System& sys, const std::vector<double>& values, const std::vector<char>* only) {
  std::vector<double> out(static_cast<std::size_t>(sys.points.nodes.grid.node_count()), std::numeric_limits<double>::quiet_NaN());
  for (std::size_t a = 0; a < sys.size(); ++a)
    if (only == nullptr || (*only)[a]) out[static_cast<std::size_t>(sys.points.nodes.nodes[a])] = values[a];
  return out;
}

FieldLayout field_layout(const Scene& scene, const System& sys) {
  const std::string& f = scene.output.format;
  const std::int64_t nodes = sys.points.nodes.grid.node_count();
  const bool sparse = nodes > kDenseOutputNodes && nodes > 4 * sys.global_size();  // large and mostly NaN
  FieldLayout layout{&sys, f == "vtp" || (f == "auto" && sparse), {}};
  if (sys.part.distributed()) {
    const int r = sys.part.ranks->rank(), ranks = sys.part.ranks->size();
    layout.piece_first = r == 0 ? 0 : sys.part.plane_cuts[static_cast<std::size_t>(r)];
    layout.piece_last = r + 1 == ranks ? sys.points.nodes.grid.dims[2] - 1 : sys.part.plane_cuts[static_cast<std::size_t>(r) + 1];
    return layout;
  }
  const MpiSession* mpi = MpiSession::current();
  if (mpi != nullptr && mpi->size() > 1) layout.slabs = slab_starts(sys.points, mpi->size());
  return layout;
}

UniformGrid FieldLayout::piece_grid() const {
  UniformGrid g = sys->points.nodes.grid;
  if (!distributed()) return g;
  g.origin[2] += g.spacing * piece_first;
  g.dims[2] = piece_last - piece_first + 1;
  return g;
}

std::pair<std::size_t, std::size_t> FieldLayout::written() const {
  return distributed() ? sys->owned() : std::pair{std::size_t{0}, sys->size()};
}

std::vector<double> FieldLayout::place(const std::vector<double>& values, const std::vector<char>* only) const {
  if (!points) {
    if (!distributed()) return scatter(*sys, values, only);
    const UniformGrid g = piece_grid();  // this rank's piece: its points in the piece's planes
    const std::int64_t first = static_cast<std::int64_t>(piece_first) * g.dims[0] * g.dims[1], count = g.node_count();
    std::vector<double> out(static_cast<std::size_t>(count), std::numeric_limits<double>::quiet_NaN());
    for (std::size_t a = 0; a < sys->size(); ++a) {
      const std::int64_t node = sys->points.nodes.nodes[a] - first;
      if (node >= 0 && node < count && (only == nullptr || (*only)[a])) out[static_cast<std::size_t>(node)] = values[a];
    }
    return out;
  }
  const auto [first, last] = written();
  std::vector<double> out(values.begin() + static_cast<std::ptrdiff_t>(first), values.begin() + static_cast<std::ptrdiff_t>(last));
  if (only != nullptr)
    for (std::size_t a = first; a < last; ++a)
      if (!(*only)[a]) out[a - first] = std::numeric_limits<double>::quiet_NaN();
  return out;
}

std::vector<DenseArray> FieldLayout::geometry(const Scene& scene, const DistanceField& field) const {
  if (!points) return geometry_arrays(scene, field, piece_grid(), false);
  const auto [first, last] = written();
  const std::size_t n = last - first;
  std::vector<DenseArray> out;
  if (wants(scene, "phase")) {
    std::vector<double> v(n);
    for (std::size_t k = 0; k < n; ++k) v[k] = phase_field(scene.spec.phase, scene.spec.epsilon, sys->s[first + k]);
    out.push_back(dense("phase", 1, std::move(v), DenseArray::Kind::Float32));
  }
  auto vectors = [&](const std::vector<Vec3>& v) {
    std::vector<double> flat(3 * n);
    for (std::size_t k = 0; k < n; ++k)
      for (std::size_t c = 0; c < 3; ++c) flat[3 * k + c] = v[first + k][c];
    return flat;
  };
  auto scalars = [&](const auto& v) {
    return std::vector<double>(v.begin() + static_cast<std::ptrdiff_t>(first), v.begin() + static_cast<std::ptrdiff_t>(last));
  };
  if (wants(scene, "normal")) out.push_back(dense("normal", 3, vectors(sys->normal), DenseArray::Kind::Float32));
  if (wants(scene, "closest")) out.push_back(dense("closest_point", 3, vectors(sys->closest)));
  if (wants(scene, "region")) out.push_back(dense("region", 1, scalars(sys->region), DenseArray::Kind::Int32));
  if (wants(scene, "sdf")) out.push_back(dense("sdf", 1, scalars(sys->s)));
  return out;
}

namespace {

/// Values k0 .. k1 − 1 of every array (tuples, components included).
std::vector<DenseArray> slice(const std::vector<DenseArray>& arrays, std::size_t k0, std::size_t k1) {
  std::vector<DenseArray> out;
  for (const DenseArray& a : arrays) {
    const auto c = static_cast<std::size_t>(a.components);
    out.push_back({a.name, a.components,
                   std::vector<double>(a.values.begin() + static_cast<std::ptrdiff_t>(k0 * c),
                                       a.values.begin() + static_cast<std::ptrdiff_t>(k1 * c)),
                   a.kind});
  }
  return out;
}

}  // namespace

void FieldLayout::write(const std::function<std::filesystem::path(const std::string&)>& path_of, const std::string& stem,
                        const std::vector<DenseArray>& arrays) const {
  const UniformGrid& g = sys->points.nodes.grid;
  const std::vector<std::int64_t>& nodes = sys->points.nodes.nodes;
  std::vector<Vec3> positions;
  if (points) {
    positions.resize(sys->size());
    for (std::size_t a = 0; a < positions.size(); ++a) positions[a] = sys->points.nodes.position(a);
  }
  if (distributed()) return write_piece(path_of, stem, arrays);
  if (slabs.empty()) {
    if (points) return write_vtp_points(path_of(name(stem)), positions, arrays);
    return write_vti(path_of(name(stem)), g, arrays);
  }
  const std::size_t ranks = slabs.size() - 1;
  const std::string ext = points ? ".vtp" : ".vti";
  std::vector<std::string> sources;
  std::vector<VtiPiece> pieces;
  const auto plane = static_cast<std::size_t>(g.dims[0]) * static_cast<std::size_t>(g.dims[1]);
  // Piece r spans the z-planes from its slab's first to the next slab's first (shared: ParaView
  // draws the cells between them), the first from 0 and the last to the grid's top.
  auto cut = [&](std::size_t r) {
    if (r == 0) return 0;
    if (r == ranks || slabs[r] >= nodes.size()) return g.dims[2] - 1;
    return static_cast<int>(static_cast<std::size_t>(nodes[slabs[r]]) / plane);
  };
  for (std::size_t r = 0; r < ranks; ++r) {
    const std::string source = stem + "_p" + std::to_string(r) + ext;
    sources.push_back(source);
    if (points) {
      write_vtp_points(path_of(source),
                       std::vector<Vec3>(positions.begin() + static_cast<std::ptrdiff_t>(slabs[r]),
                                         positions.begin() + static_cast<std::ptrdiff_t>(slabs[r + 1])),
                       slice(arrays, slabs[r], slabs[r + 1]));
    } else {
      const int z0 = cut(r), z1 = std::max(z0, cut(r + 1));
      write_vti_piece(path_of(source), g, z0, z1,
                      slice(arrays, static_cast<std::size_t>(z0) * plane, static_cast<std::size_t>(z1 + 1) * plane));
      pieces.push_back({z0, z1, source});
    }
  }
  if (points) return write_pvtp(path_of(name(stem)), sources, arrays);
  write_pvti(path_of(name(stem)), g, pieces, arrays);
}

// A distributed system: this rank's piece; rank 0 also writes the header, which lists every
// rank's piece (the same extents each rank computed for its own), and asks path_of for every
// piece's name, so that the staging directory moves them all in.
void FieldLayout::write_piece(const std::function<std::filesystem::path(const std::string&)>& path_of, const std::string& stem,
                              const std::vector<DenseArray>& arrays) const {
  const UniformGrid& g = sys->points.nodes.grid;
  const int rank = sys->part.ranks->rank(), ranks = sys->part.ranks->size();
  const std::string ext = points ? ".vtp" : ".vti";
  auto source = [&](int r) { return stem + "_p" + std::to_string(r) + ext; };
  if (points) {
    const auto [first, last] = written();
    std::vector<Vec3> positions(last - first);
    for (std::size_t a = first; a < last; ++a) positions[a - first] = sys->points.nodes.position(a);
    write_vtp_points(path_of(source(rank)), positions, arrays);
  } else {
    write_vti_piece(path_of(source(rank)), g, piece_first, piece_last, arrays);
  }
  if (rank != 0) return;
  std::vector<std::string> sources;
  std::vector<VtiPiece> pieces;
  const std::vector<int>& cuts = sys->part.plane_cuts;
  for (int r = 0; r < ranks; ++r) {
    sources.push_back(source(r));
    if (r > 0) path_of(source(r));  // written by rank r into the same directory
    const int z0 = r == 0 ? 0 : cuts[static_cast<std::size_t>(r)];
    const int z1 = r + 1 == ranks ? g.dims[2] - 1 : cuts[static_cast<std::size_t>(r) + 1];
    pieces.push_back({z0, z1, source(r)});
  }
  if (points) return write_pvtp(path_of(name(stem)), sources, arrays);
  write_pvti(path_of(name(stem)), g, pieces, arrays);
}

}  // namespace nlgeo::app
