// Example 1: the signed distance of a surface mesh on a grid, for ParaView.
//
//   build/examples/ex1_distance [MESH] [H] [OUT.vti]      (defaults: data/meshes/spot.obj 0.02 distance.vti)
//
// Loads a mesh (STL, OBJ, PLY or OFF), builds the exact signed distance (negative inside, the sign
// robust to holes and bad winding), queries it at every node of a grid of spacing H around the
// mesh and writes the distance s and the outward normal n = ∇s as VTK ImageData. In ParaView,
// a Contour of "sdf" at 0 is the surface and a Slice coloured by "sdf" shows the field.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <vector>

#include <nlgeo/geometry/exact_distance.hpp>
#include <nlgeo/geometry/mesh_io.hpp>
#include <nlgeo/geometry/triangle_mesh.hpp>
#include <nlgeo/geometry/uniform_grid.hpp>
#include <nlgeo/geometry/vtk_writer.hpp>

int main(int argc, char** argv) {
  const std::string mesh_file = argc > 1 ? argv[1] : NLGEO_EXAMPLE_DATA "/meshes/spot.obj";
  const double h = argc > 2 ? std::atof(argv[2]) : 0.02;
  const std::string out = argc > 3 ? argv[3] : "distance.vti";
  try {
    const nlgeo::TriangleMesh mesh = nlgeo::load_mesh(mesh_file);
    const nlgeo::ExactDistance distance(mesh);

    // A grid over the mesh's bounding box, grown by three cells on every side.
    const nlgeo::BoundingBox box = nlgeo::bounding_box(mesh);
    nlgeo::UniformGrid grid;
    for (int a = 0; a < 3; ++a) {
      grid.origin[a] = box.min[a] - 3.0 * h;
      grid.dims[a] = static_cast<int>((box.max[a] - box.min[a]) / h) + 7;
    }
    grid.spacing = h;

    nlgeo::DenseArray sdf{.name = "sdf", .components = 1, .values = {}, .kind = nlgeo::DenseArray::Kind::Float64};
    nlgeo::DenseArray normal{.name = "normal", .components = 3, .values = {}, .kind = nlgeo::DenseArray::Kind::Float32};
    std::int64_t inside = 0;
    for (std::int64_t i = 0; i < grid.node_count(); ++i) {
      const nlgeo::SurfacePoint q = distance.query(grid.position(grid.coord(i)));
      sdf.values.push_back(q.s);
      normal.values.insert(normal.values.end(), q.normal.begin(), q.normal.end());
      inside += q.s < 0.0 ? 1 : 0;
    }
    nlgeo::write_vti(out, grid, {sdf, normal});
    std::printf("%s: %zu triangles; %lld grid nodes, %lld inside (volume %.4g); wrote %s\n", mesh_file.c_str(), mesh.triangles.size(),
                static_cast<long long>(grid.node_count()), static_cast<long long>(inside), static_cast<double>(inside) * h * h * h,
                out.c_str());
    return 0;
  } catch (const std::exception& e) {  // nlgeo's errors name the problem and the fix
    std::fprintf(stderr, "ex1_distance: %s\n", e.what());
    return 1;
  }
}
