// The scene's data made into the libraries' types: analytic shapes, region rules as a distance
// field, boundary conditions from compiled expressions, and [[problem.boundary]] entries matched
// to region ids.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlgeo/geometry/analytic_shapes.hpp>
#include <nlgeo/geometry/surface_query.hpp>
#include <nlgeo/nonlocal/problem.hpp>

#include "apps/common/expression.hpp"
#include "apps/common/scene.hpp"

namespace nlgeo::app {

/// A shape whose region comes from the scene's rules, evaluated at the closest point and normal.
class RegionRuleField final : public DistanceField {
 public:
  RegionRuleField(const DistanceField& base, const std::vector<std::pair<int, const Expression*>>& rules) : base_(base), rules_(rules) {}
  SurfacePoint query(const Vec3& x) const override {
    SurfacePoint q = base_.query(x);
    q.region = region_at(q.closest, q.normal, q.region);
    return q;
  }
  /// The shape's faces, each foot point with the region the rules give it.
  int face_count() const override { return base_.face_count(); }
  FaceSample face_query(int face, const Vec3& x) const override {
    FaceSample f = base_.face_query(face, x);
    f.region = region_at(f.closest, f.normal, f.region);
    return f;
  }

 private:
  int region_at(const Vec3& p, const Vec3& n, int region) const;

  const DistanceField& base_;
  std::vector<std::pair<int, const Expression*>> rules_;
};

/// The analytic shape [geometry] names. @throw SceneError for an unknown shape.
std::unique_ptr<AnalyticShape> make_shape(const SceneGeometry& g);

/// "'a', 'b'" (or "(none)"), for messages that list names.
std::string names_list(const std::vector<std::string>& names);

/// The scene's expressions, each compiled once (the data checks and the boundary conditions share
/// them) and labelled with its key, so a value that is not finite later names where it came from.
struct CompiledData {
  std::map<const SceneExpression*, std::shared_ptr<Expression>> keep;  // shared with the std::functions that read them
  std::shared_ptr<Expression> add(const SceneExpression& e, const std::vector<std::string>& vars);
};

/// The boundary condition of one [[problem.boundary]] entry: a flux whose g reads u becomes a
/// nonlinear condition (with dg_du, or a central difference). @throw SceneError for a flux that
/// reads both u and t, or an expression that does not compile.
BoundaryCondition make_condition(const SceneBoundary& b, CompiledData& data);

/// Matches [[problem.boundary]] entries to region ids: a named entry to its region, "*" to the
/// rest. Regions that hold no triangle (`used` false) need no entry.
/// @throw SceneError for a name no group or rule defines, or a used region without an entry.
std::vector<const SceneBoundary*> match_boundary_entries(const Scene& scene, const std::vector<std::string>& region_names,
                                                         const std::vector<bool>& used);

}  // namespace nlgeo::app
