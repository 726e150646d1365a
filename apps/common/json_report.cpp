#include "apps/common/json_report.hpp"

#include <algorithm>

#include <nlgeo/geometry/atomic_file.hpp>

namespace nlgeo::app {

nlohmann::json to_json(const BoundingBox& box) {
  return {{"min", {box.min[0], box.min[1], box.min[2]}}, {"max", {box.max[0], box.max[1], box.max[2]}}};
}

namespace {

nlohmann::json points(const std::vector<Vec3>& where) {
  nlohmann::json a = nlohmann::json::array();
  for (const Vec3& p : where) a.push_back({p[0], p[1], p[2]});
  return a;
}

}  // namespace

nlohmann::json to_json(const HoleReport& h) {
  nlohmann::json j = {{"boundary_edges", h.boundary_edges},
                      {"centroid", {h.centroid[0], h.centroid[1], h.centroid[2]}},
                      {"span", h.span},
                      {"part_diagonal", h.part_diagonal},
                      {"filled", h.filled}};
  if (h.filled) {
    j["area"] = h.area;
    j["faces"] = h.faces;
    j["new_vertices"] = h.vertices;
    j["plane_distance"] = h.plane_distance;
    j["faired"] = h.faired;
    j["method"] = h.method;
  } else if (!h.reason.empty()) {
    j["reason"] = h.reason;
  }
  return j;
}

nlohmann::json to_json(const std::vector<HoleReport>& holes) {
  nlohmann::json a = nlohmann::json::array();
  for (const HoleReport& h : holes) a.push_back(to_json(h));
  return a;
}

nlohmann::json to_json(const MeshReport& r) {
  nlohmann::json regions = nlohmann::json::array();
  for (const auto& region : r.regions) regions.push_back({{"name", region.name}, {"triangles", region.triangles}});
  return {
      {"vertices", r.vertices},
      {"triangles", r.triangles},
      {"bounding_box", to_json(r.bounds)},
      {"surface_area", r.area},
      {"enclosed_volume", r.signed_volume},
      {"closed", r.closed},
      {"boundary_edges", r.boundary_edges},
      {"non_manifold_edges", r.non_manifold_edges},
      {"consistently_oriented", r.consistently_oriented},
      {"orientation_conflicts", r.orientation_conflicts},
      {"outward", r.outward},
      {"components", r.components},
      {"non_orientable_components", r.non_orientable_components},
      {"degenerate_faces", r.degenerate_faces},
      {"degenerate_faces_at", points(r.degenerate_where)},
      {"holes", to_json(r.holes)},
      {"self_intersections", r.self_intersections},
      {"self_intersections_capped", r.self_intersections_capped},
      {"defect_triangles", r.defect_triangles.size()},
      {"regions", regions},
      {"orientation",
       {{"reversed_triangles", r.orientation.flipped.size()},
        {"rewound_triangles", r.orientation.rewound_triangles},
        {"reversed_closed_components", r.orientation.reversed_closed_components},
        {"cavities", r.orientation.cavities},
        {"reversed_open_components", r.orientation.reversed_open_components},
        {"note", "applied automatically by sdf and solve before the signed distance"}}},
      {"usable_for_signed_distance", r.usable_for_signed_distance},
      {"unusable_reason", r.unusable_reason},
      {"warnings",
       [&] {
         std::vector<std::string> all = r.warnings;
         if (!r.orientation_warning.empty()) all.insert(all.begin(), r.orientation_warning);
         return all;
       }()},
  };
}

nlohmann::json to_json(const MeshPreparationLog& log) {
  const DegenerateFaceLog& d = log.degenerate;
  return {{"degenerate_faces_absorbed",
           {{"faces", d.degenerate_faces},
            {"collapsed", d.needles},
            {"caps_split", d.caps},
            {"merged_vertices", d.merged_vertices},
            {"split_faces", d.split_faces},
            {"removed_faces", d.removed_faces}}},
          {"removed_degenerate_faces", log.repairs.removed_degenerate + d.degenerate_faces},
          {"holes", to_json(log.holes)},
          {"holes_filled", std::count_if(log.holes.begin(), log.holes.end(), [](const HoleReport& h) { return h.filled; })},
          {"stitched_vertices", log.repairs.merged_vertices},
          {"flipped_triangles", log.repairs.flipped_triangles + log.reversed_triangles},
          {"oriented_triangles", log.reversed_triangles},
          {"buried_triangles_removed", log.buried_triangles_removed}};
}

nlohmann::json to_json(const AreaIdentity& a) {
  nlohmann::json j = {
      {"mesh_area", a.exact_area}, {"layer_sum", a.layer_sum}, {"relative_error", a.relative_error}, {"layer_nodes", a.layer_nodes}};
  if (a.corrected) {
    j["layer_sum_curvature_corrected"] = a.layer_sum_corrected;
    j["relative_error_curvature_corrected"] = a.relative_error_corrected;
  }
  return j;
}

nlohmann::json to_json(const std::vector<StageTime>& stages) {
  nlohmann::json j = nlohmann::json::array();
  for (const auto& s : stages) j.push_back({{"stage", s.name}, {"seconds", s.seconds}});
  return j;
}

void write_json_file(const std::filesystem::path& path, const nlohmann::json& value) {
  AtomicFile file(path);
  file.stream() << value.dump(2) << '\n';
  file.commit();
}

}  // namespace nlgeo::app
