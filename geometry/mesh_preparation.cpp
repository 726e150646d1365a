#include "geometry/mesh_preparation.hpp"

#include "geometry/errors.hpp"
#include "geometry/mesh_orientation.hpp"
#include "geometry/winding_number.hpp"

namespace nlgeo {
namespace {

/// Removes `buried` (ascending) from the mesh and renumbers the check's defect triangles.
void remove_triangles(PreparedMesh& p, const std::vector<int>& buried) {
  std::vector<int> new_index(p.mesh.triangles.size(), -1);
  TriangleMesh kept;
  kept.vertices = p.mesh.vertices;
  kept.region_names = p.mesh.region_names;
  std::size_t b = 0;
  for (std::size_t t = 0; t < p.mesh.triangles.size(); ++t) {
    if (b < buried.size() && buried[b] == static_cast<int>(t)) {
      ++b;
      continue;
    }
    new_index[t] = static_cast<int>(kept.triangles.size());
    kept.triangles.push_back(p.mesh.triangles[t]);
    kept.triangle_region.push_back(p.mesh.triangle_region[t]);
  }
  std::vector<int> defects;
  for (int t : p.check.defect_triangles)
    if (new_index[static_cast<std::size_t>(t)] >= 0) defects.push_back(new_index[static_cast<std::size_t>(t)]);
  p.check.defect_triangles = std::move(defects);
  p.mesh = std::move(kept);
}

}  // namespace

PreparedMesh prepare_mesh(TriangleMesh mesh, const std::string& name, const MeshPreparationOptions& options) {
  PreparedMesh p;
  if (options.repair) mesh = repair_mesh(mesh, MeshRepairOptions{}, &p.log.repairs);
  p.check = check_mesh(mesh, MeshCheckOptions{.self_intersections = options.self_intersections});
  if (!p.check.usable_for_signed_distance)
    throw InputError("the mesh '" + name + "' cannot define a domain: " + p.check.unusable_reason +
                     "; give a surface that encloses a volume (an open, self-intersecting or inconsistently wound one is fine)");
  const OrientationFix& fix = p.check.orientation;
  p.mesh = fix.changes_anything() ? apply_orientation(mesh, fix) : std::move(mesh);
  p.log.reversed_triangles = static_cast<std::int64_t>(fix.flipped.size());
  if (fix.changes_anything())
    p.changes.push_back("reversed " + std::to_string(fix.flipped.size()) +
                        " triangles to orient every component consistently and outward (" + describe(fix, p.check.orientation_conflicts) +
                        "); nlgeo check --repair --save writes the oriented mesh");
  // Overlapping parts: the faces of each inside the other bound nothing, and a distance to them
  // would put boundary layers and thin walls deep inside the part.
  if (p.check.self_intersections > 0) {
    const std::vector<int> buried = buried_triangles(p.mesh, WindingNumber(p.mesh));
    if (!buried.empty()) {
      remove_triangles(p, buried);
      p.log.buried_triangles_removed = static_cast<std::int64_t>(buried.size());
      p.changes.push_back("removed " + std::to_string(buried.size()) + " faces buried inside overlapping parts (they bound nothing)");
    }
  }
  return p;
}

}  // namespace nlgeo
