// Fuzz target: bytes -> the mesh loader `nlgeo check` uses -> the mesh check.
//
// Every input is tried as each of the four formats ("stl", "obj", "ply", "off"), so a corpus file is
// an ordinary mesh file of any format, and an STL-looking input also reaches the OBJ, PLY and OFF
// paths (assimp picks its importer from the format it is told). A typed nlgeo::Error is an expected
// outcome; any other exception, a broken postcondition of load_mesh or check_mesh (their headers),
// a crash, a sanitizer report or a leak is a bug.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <nlgeo/geometry/errors.hpp>
#include <nlgeo/geometry/mesh_check.hpp>
#include <nlgeo/geometry/mesh_io.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>

#include "tests/fuzz/fuzz_support.hpp"

namespace {

constexpr const char* kTarget = "fuzz_mesh";
using nlgeo_fuzz::require;

/// What load_mesh promises about a mesh it returns (geometry/mesh_io.hpp, triangle_mesh.hpp).
void check_loaded(const nlgeo::TriangleMesh& mesh, const std::string& format) {
  const std::string where = " (as " + format + ")";
  require(!mesh.triangles.empty(), kTarget, "load_mesh returned a mesh without triangles" + where);
  require(mesh.triangle_region.size() == mesh.triangles.size(), kTarget,
          "triangle_region has " + std::to_string(mesh.triangle_region.size()) + " entries for " + std::to_string(mesh.triangles.size()) +
              " triangles" + where);
  require(!mesh.region_names.empty(), kTarget, "mesh without a region" + where);
  const auto vertices = static_cast<std::int64_t>(mesh.vertices.size());
  bool any_area = false;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (const int v : mesh.triangles[t])
      require(v >= 0 && v < vertices, kTarget,
              "triangle " + std::to_string(t) + " has vertex index " + std::to_string(v) + " of " + std::to_string(vertices) + where);
    const int r = mesh.triangle_region[t];
    require(r >= 0 && static_cast<std::size_t>(r) < mesh.region_names.size(), kTarget,
            "triangle " + std::to_string(t) + " has region " + std::to_string(r) + where);
    any_area = any_area || nlgeo::triangle_area(mesh, static_cast<int>(t)) > 0.0;
  }
  require(any_area, kTarget, "load_mesh returned only zero-area triangles" + where);
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v)
    require(nlgeo::all_finite(mesh.vertices[v]), kTarget, "vertex " + std::to_string(v) + " is not finite" + where);
  // Welded: no two vertices with equal coordinates (the loader welds by exact value, -0.0 = 0.0).
  std::vector<nlgeo::Vec3> sorted = mesh.vertices;
  std::sort(sorted.begin(), sorted.end());
  require(std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end(), kTarget,
          "two vertices with equal coordinates after welding" + where);
}

/// What check_mesh promises (geometry/mesh_check.hpp).
void check_report(const nlgeo::TriangleMesh& mesh, const nlgeo::MeshReport& r, const std::string& format) {
  const std::string where = " (as " + format + ")";
  const auto triangles = static_cast<std::int64_t>(mesh.triangles.size());
  require(r.vertices == static_cast<std::int64_t>(mesh.vertices.size()) && r.triangles == triangles, kTarget,
          "report counts differ from the mesh" + where);
  require(r.degenerate_faces >= 0 && r.degenerate_faces <= triangles && r.boundary_edges >= 0 && r.non_manifold_edges >= 0 &&
              r.orientation_conflicts >= 0 && r.self_intersections >= 0 && r.components >= 1 && r.non_orientable_components >= 0 &&
              r.non_orientable_components <= r.components,
          kTarget, "a report count out of range" + where);
  require(r.closed == (r.boundary_edges == 0 && r.non_manifold_edges == 0), kTarget, "closed disagrees with edges" + where);
  require(r.usable_for_signed_distance == r.unusable_reason.empty(), kTarget,
          "usable_for_signed_distance disagrees with unusable_reason" + where);
  require(std::is_sorted(r.defect_triangles.begin(), r.defect_triangles.end()) &&
              std::adjacent_find(r.defect_triangles.begin(), r.defect_triangles.end()) == r.defect_triangles.end(),
          kTarget, "defect_triangles not sorted and unique" + where);
  for (const int t : r.defect_triangles)
    require(t >= 0 && t < triangles, kTarget, "defect triangle " + std::to_string(t) + " out of range" + where);
  std::int64_t in_regions = 0;
  for (const nlgeo::RegionCount& c : r.regions) in_regions += c.triangles;
  require(in_regions == triangles, kTarget, "region counts do not add up to the triangles" + where);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) { return 0; }

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  for (const char* format : {"stl", "obj", "ply", "off"}) {
    nlgeo::TriangleMesh mesh;
    try {
      mesh = nlgeo::load_mesh_from_memory(bytes, format, std::string("fuzz.") + format, {});
    } catch (const nlgeo::Error&) {
      continue;  // a refused file: the expected outcome for most inputs
    } catch (...) {
      nlgeo_fuzz::unexpected_exception(kTarget, (std::string("load_mesh_from_memory as ") + format).c_str());
    }
    check_loaded(mesh, format);
    try {
      check_report(mesh, nlgeo::check_mesh(mesh), format);
    } catch (const nlgeo::Error&) {
    } catch (...) {
      nlgeo_fuzz::unexpected_exception(kTarget, (std::string("check_mesh after loading as ") + format).c_str());
    }
  }
  return 0;
}
