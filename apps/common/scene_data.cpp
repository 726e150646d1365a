#include "apps/common/scene_data.hpp"

#include <algorithm>
#include <cmath>

namespace nlgeo::app {

int RegionRuleField::region_at(const Vec3& p, const Vec3& n, int region) const {
  for (const auto& [id, rule] : rules_)
    if ((*rule)({p[0], p[1], p[2], n[0], n[1], n[2]}) != 0.0) region = id;
  return region;
}

std::unique_ptr<AnalyticShape> make_shape(const SceneGeometry& g) {
  if (g.shape == "interval") return make_interval(g.min[0], g.max[0]);
  if (g.shape == "disc") return make_disc(g.center, g.radius);
  if (g.shape == "ball") return make_ball(g.center, g.radius);
  if (g.shape == "box") return make_box(g.min, g.max);
  if (g.shape == "cylinder") return make_cylinder(g.center, g.axis, g.radius, g.half_length);
  if (g.shape == "torus") return make_torus(g.center, g.axis, g.major_radius, g.minor_radius);
  throw SceneError("geometry.shape: unknown shape '" + g.shape + "'");
}

std::string names_list(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "'" : ", '") + n + "'";
  return s.empty() ? "(none)" : s;
}

std::shared_ptr<Expression> CompiledData::add(const SceneExpression& e, const std::vector<std::string>& vars) {
  if (auto it = keep.find(&e); it != keep.end()) return it->second;
  try {
    auto p = std::make_shared<Expression>(e.text, vars);
    p->set_label(e.where + ": " + e.key);
    keep.emplace(&e, p);
    return p;
  } catch (const ParameterError& err) {
    throw SceneError(e.where + ": " + e.key + ": " + err.what());
  }
}

BoundaryCondition make_condition(const SceneBoundary& b, CompiledData& data) {
  BoundaryCondition bc;
  if (b.type == BoundaryKind::flux) {
    auto g = data.add(b.g, boundary_variables());
    if (g->uses("u")) {
      if (g->uses("t"))
        throw SceneError(b.g.where + ": " + b.g.key +
                         ": a flux that depends on u cannot also depend on t (the Newton iteration is for steady data); drop t or u");
      bc.kind = BoundaryKind::nonlinear;
      bc.nonlinear = [g](const Vec3& p, const Vec3& n, double u) { return (*g)({p[0], p[1], p[2], n[0], n[1], n[2], 0.0, u}); };
      if (b.dg_du.given()) {
        auto d = data.add(b.dg_du, boundary_variables());
        bc.nonlinear_derivative = [d](const Vec3& p, const Vec3& n, double u) {
          return (*d)({p[0], p[1], p[2], n[0], n[1], n[2], 0.0, u});
        };
      } else {
        bc.nonlinear_derivative = [g](const Vec3& p, const Vec3& n, double u) {
          const double e = 1e-6 * (1.0 + std::abs(u));
          return ((*g)({p[0], p[1], p[2], n[0], n[1], n[2], 0.0, u + e}) - (*g)({p[0], p[1], p[2], n[0], n[1], n[2], 0.0, u - e})) /
                 (2.0 * e);
        };
      }
    } else {
      bc.kind = BoundaryKind::flux;
      bc.flux_is_constant = g->is_constant();
      bc.flux = [g](const Vec3& p, const Vec3& n, double t) { return (*g)({p[0], p[1], p[2], n[0], n[1], n[2], t, 0.0}); };
    }
  } else if (b.type == BoundaryKind::robin) {
    bc.kind = BoundaryKind::robin;
    bc.alpha = b.alpha;
    if (b.u_inf.given()) {
      auto a = data.add(b.u_inf, surface_variables());
      bc.ambient = [a](const Vec3& p, const Vec3& n, double t) { return (*a)({p[0], p[1], p[2], n[0], n[1], n[2], t}); };
    } else {
      bc.ambient = [](const Vec3&, const Vec3&, double) { return 0.0; };
    }
  } else {
    bc.kind = BoundaryKind::value;
    auto v = data.add(b.value, surface_variables());
    bc.value = [v](const Vec3& x, const Vec3& n, double t) { return (*v)({x[0], x[1], x[2], n[0], n[1], n[2], t}); };
  }
  return bc;
}

std::vector<const SceneBoundary*> match_boundary_entries(const Scene& scene, const std::vector<std::string>& region_names,
                                                         const std::vector<bool>& used) {
  const SceneProblem& problem = scene.problem;
  const SceneBoundary* star = nullptr;
  std::vector<const SceneBoundary*> entry_of(region_names.size(), nullptr);
  for (std::size_t i = 0; i < problem.boundary.size(); ++i) {
    const SceneBoundary& b = problem.boundary[i];
    if (b.region == "*") {
      star = &b;
      continue;
    }
    auto it = std::find(region_names.begin(), region_names.end(), b.region);
    if (it == region_names.end())
      throw SceneError(b.where + ": problem.boundary[" + std::to_string(i) +
                       "].region: no mesh group or [[geometry.region]] rule is named '" + b.region +
                       "' (regions: " + names_list(region_names) + "); use one of them, \"*\", or add a rule");
    entry_of[static_cast<std::size_t>(it - region_names.begin())] = &b;
  }
  for (std::size_t r = 0; r < region_names.size(); ++r) {
    if (entry_of[r] == nullptr) entry_of[r] = star;
    if (entry_of[r] == nullptr && used[r])
      throw SceneError(scene.file.string() + ": problem.boundary: region '" + region_names[r] +
                       "' has no boundary condition; add a [[problem.boundary]] with region = \"" + region_names[r] +
                       "\" or region = \"*\" (e.g. an insulated wall: type = \"flux\", g = 0)");
    if (entry_of[r] == nullptr) entry_of[r] = &problem.boundary.front();  // no node maps to it
  }
  return entry_of;
}

}  // namespace nlgeo::app
