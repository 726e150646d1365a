#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <sstream>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/named_enum.hpp>
#include <nlgeo/nonlocal/consistent_layer.hpp>
#include <nlgeo/nonlocal/problem.hpp>
#include <nlgeo/nonlocal/system_builder.hpp>

namespace nlgeo {

Formulation parse_formulation(const std::string& name) { return parse_named_enum<Formulation>(name, kFormulations, "formulation"); }

LayerChoice parse_layer_choice(const std::string& name) { return parse_named_enum<LayerChoice>(name, kLayerChoices, "layer"); }

Domain analytic_domain(const AnalyticShape& shape) {
  Domain dom;
  dom.field = &shape;
  dom.dimension = shape.dimension();
  dom.bounds = shape.bounds();
  dom.principal_curvatures = [&shape](const Vec3& x) { return shape.principal_curvatures(x); };
  dom.convex = shape.convex();
  return dom;
}

const BoundaryCondition& System::condition(int r) const {
  const auto& b = spec.boundary;
  return b[std::min(static_cast<std::size_t>(std::max(r, 0)), b.size() - 1)];
}

bool System::cut(std::size_t a, std::size_t b) const {
  if (cut_pairs.empty()) return false;
  const CutPair key{static_cast<std::int32_t>(a), static_cast<std::int32_t>(b), 0};
  return std::binary_search(cut_pairs.begin(), cut_pairs.end(), key);
}

UniformGrid covering_grid(const BoundingBox& bounds, int dimension, double h, double margin) {
  UniformGrid g;
  g.dimension = dimension;
  g.spacing = h;
  const int pad = static_cast<int>(std::ceil(margin / h)) + 1;
  for (int k = 0; k < 3; ++k) {
    const auto a = static_cast<std::size_t>(k);
    if (k >= dimension) {
      g.origin[a] = 0.0;
      g.dims[a] = 1;
      continue;
    }
    const double extent = bounds.max[a] - bounds.min[a];
    const auto cells = static_cast<std::int64_t>(std::ceil(extent / h - 1e-9));
    g.origin[a] = bounds.min[a] + (0.5 - pad) * h;
    const std::int64_t dims = cells + 2 * pad;
    if (dims > 1 << 20)
      throw ParameterError("the grid would have " + std::to_string(dims) + " nodes along an axis; h = " + format_number(h) +
                           " is too small for the part");
    g.dims[a] = static_cast<int>(dims);
  }
  if (g.node_count() > 2'000'000'000LL)
    throw ParameterError("the grid covering the part would have " + std::to_string(g.node_count()) + " nodes; use a larger h");
  return g;
}

BandReach band_reach(const ProblemSpec& spec) {
  const double delta = spec.horizon, eps = spec.epsilon > 0.0 ? spec.epsilon : delta;
  BandReach layer;
  switch (spec.formulation) {
    case Formulation::vc_local:
    case Formulation::vc_nonlocal:
      if (spec.layer == LayerChoice::kernel) {
        BoundaryLayerOptions lo;
        lo.kernel = spec.layer_kernel;
        lo.epsilon = eps;
        lo.sigma = spec.sigma;
        layer = {eps * layer_support(lo), "layer support eps*sigma"};
      } else if (spec.tangential_correction) {
        layer = {2.0 * delta, "consistent layer with the tangential correction (2 delta)"};
      } else {
        // Rows as far as δ deep, and cut-cell points up to half a cell diagonal outside Γ, whose
        // neighbours lie up to δ further out.
        const double outside = spec.cut_cells ? 0.5 * std::sqrt(3.0) * spec.spacing : 0.0;
        layer = {delta + outside, spec.cut_cells ? "consistent layer (delta + half a cell diagonal)" : "consistent layer (delta)"};
      }
      break;
    case Formulation::ddm:
      layer = spec.phase == PhaseField::tanh ? BandReach{3.0 * eps, "tanh phase field (3 eps)"} : BandReach{eps, "phase field (eps)"};
      break;
    case Formulation::csr_sph:
    case Formulation::sph:
      layer = {eps, "SPH kernel support (eps)"};
      break;
  }
  BandReach reach = layer.depth >= delta ? layer : BandReach{delta, "horizon delta"};
  if (spec.formulation == Formulation::vc_nonlocal) {
    const double mu = spec.mu > 0.0 ? spec.mu : delta;
    if (layer.depth + mu > reach.depth) reach = {layer.depth + mu, "layer depth + averaging support mu"};
  }
  return reach;
}

System build_system(const Domain& domain, const ProblemSpec& spec, const ProgressFn& progress, std::shared_ptr<const Collective> ranks,
                    std::vector<double> z_cuts) {
  SystemBuilder builder(domain, spec, progress, std::move(ranks), std::move(z_cuts));
  builder.select_points();
  builder.build_operator();
  builder.locate_points();
  builder.correct_tangential_moments();
  builder.build_layer();
  builder.average_nonlocally();
  return builder.take();
}

}  // namespace nlgeo
