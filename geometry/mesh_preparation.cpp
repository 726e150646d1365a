#include <algorithm>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/hole_filling.hpp>
#include <nlgeo/geometry/mesh_orientation.hpp>
#include <nlgeo/geometry/mesh_preparation.hpp>
#include <nlgeo/geometry/winding_number.hpp>

namespace nlgeo {
namespace {

/// Removes `buried` (ascending) from the mesh; returns each old triangle's new index (−1: removed).
std::vector<int> remove_triangles(TriangleMesh& mesh, const std::vector<int>& buried) {
  std::vector<int> new_index(mesh.triangles.size(), -1);
  TriangleMesh kept;
  kept.vertices = mesh.vertices;
  kept.region_names = mesh.region_names;
  std::size_t b = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (b < buried.size() && buried[b] == static_cast<int>(t)) {
      ++b;
      continue;
    }
    new_index[t] = static_cast<int>(kept.triangles.size());
    kept.triangles.push_back(mesh.triangles[t]);
    kept.triangle_region.push_back(mesh.triangle_region[t]);
  }
  mesh = std::move(kept);
  return new_index;
}

/// The preparation's steps, in order, over the state they share.
class Preparation {
 public:
  Preparation(TriangleMesh mesh, const std::string& name, const MeshPreparationOptions& options)
      : mesh_(std::move(mesh)), name_(name), options_(options) {}

  // Faces with no area open a closed surface to every edge test: absorbed before anything reads it.
  void absorb_degenerate() {
    mesh_ = absorb_degenerate_faces(mesh_, degenerate_face_tolerance(mesh_), &p_.log.degenerate);
    if (p_.log.degenerate.changed()) p_.changes.push_back(describe(p_.log.degenerate));
  }
  void repair() {
    if (options_.repair)
      mesh_ = repair_mesh(mesh_, MeshRepairOptions{.remove_degenerate = false, .orient_outward = false}, &p_.log.repairs);
  }
  void check() {
    p_.check = check_mesh(mesh_, MeshCheckOptions{.self_intersections = options_.self_intersections});
    if (!p_.check.usable_for_signed_distance)
      throw InputError("the mesh '" + name_ + "' cannot define a domain: " + p_.check.unusable_reason +
                       "; give a surface that encloses a volume (an open, self-intersecting or inconsistently wound one is fine)");
  }
  void orient() {
    const OrientationFix& fix = p_.check.orientation;
    if (!fix.changes_anything()) return;
    mesh_ = apply_orientation(mesh_, fix);
    p_.log.reversed_triangles = static_cast<std::int64_t>(fix.flipped.size());
    p_.changes.push_back("reversed " + std::to_string(fix.flipped.size()) +
                         " triangles to orient every component consistently and outward (" + describe(fix, p_.check.orientation_conflicts) +
                         "); nlgeo check --repair --save writes the oriented mesh");
    changed_ = true;
  }
  // Open meshes: a patch makes the domain's boundary the mesh's own (geometry/hole_filling).
  void fill() {
    const HoleFilling which = options_.repair ? HoleFilling::all : options_.fill_holes;
    if (which == HoleFilling::none || p_.check.boundary_edges == 0) return;
    FilledHoles filled = fill_holes(mesh_, HoleFillingOptions{.which = which});
    p_.log.holes = filled.holes;
    if (filled.filled() == 0) return;
    DegenerateFaceLog slivers;  // a patch's triangulation may leave some of its own
    mesh_ = absorb_degenerate_faces(filled.mesh, degenerate_face_tolerance(filled.mesh), &slivers);
    p_.changes.push_back(describe(filled));
    changed_ = true;
  }
  // Overlapping parts: the faces of each inside the other bound nothing, and a distance to them
  // would put boundary layers and thin walls deep inside the part.
  void remove_buried() {
    if (p_.check.self_intersections == 0) return;
    const std::vector<int> buried = buried_triangles(mesh_, WindingNumber(mesh_));
    if (buried.empty()) return;
    const std::vector<int> new_index = remove_triangles(mesh_, buried);
    std::vector<int> crossing;
    for (int t : p_.check.self_intersecting_triangles)
      if (new_index[static_cast<std::size_t>(t)] >= 0) crossing.push_back(new_index[static_cast<std::size_t>(t)]);
    p_.check.self_intersecting_triangles = std::move(crossing);
    p_.log.buried_triangles_removed = static_cast<std::int64_t>(buried.size());
    p_.changes.push_back("removed " + std::to_string(buried.size()) + " faces buried inside overlapping parts (they bound nothing)");
    changed_ = true;
  }
  // The check describes the mesh the run uses: recounted once anything changed (the
  // self-intersection test, the slowest, is carried over).
  PreparedMesh finish() {
    if (changed_) {
      MeshReport before = std::move(p_.check);
      p_.check = check_mesh(mesh_, MeshCheckOptions{.self_intersections = false});
      p_.check.self_intersections = before.self_intersections;
      p_.check.self_intersections_capped = before.self_intersections_capped;
      p_.check.self_intersecting_triangles = std::move(before.self_intersecting_triangles);
      std::vector<int>& defects = p_.check.defect_triangles;
      defects.insert(defects.end(), p_.check.self_intersecting_triangles.begin(), p_.check.self_intersecting_triangles.end());
      std::sort(defects.begin(), defects.end());
      defects.erase(std::unique(defects.begin(), defects.end()), defects.end());
      for (const std::string& w : before.warnings)
        if (w.find("self-intersecting") != std::string::npos) p_.check.warnings.push_back(w);
    }
    p_.mesh = std::move(mesh_);
    return std::move(p_);
  }

 private:
  TriangleMesh mesh_;
  const std::string& name_;
  const MeshPreparationOptions& options_;
  PreparedMesh p_;
  bool changed_ = false;
};

}  // namespace

PreparedMesh prepare_mesh(TriangleMesh mesh, const std::string& name, const MeshPreparationOptions& options) {
  Preparation run(std::move(mesh), name, options);
  run.absorb_degenerate();
  run.repair();
  run.check();
  run.orient();
  run.fill();
  run.remove_buried();
  return run.finish();
}

}  // namespace nlgeo
