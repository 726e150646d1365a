# Geometry: meshes, mesh I/O and checks, signed distance backends, analytic shapes, grids,
# boundary layers and phase fields, and the VTK/VDB writers.
add_library(nlgeo_geometry
  analytic_shapes.cpp
  atomic_file.cpp
  boundary_layer.cpp
  curvature.cpp
  degenerate_faces.cpp
  distance_band.cpp
  band_field.cpp
  smooth_normals.cpp
  smooth_surface.cpp
  surface_domain.cpp
  surface_study.cpp
  exact_distance.cpp
  hole_filling.cpp
  input_file.cpp
  mesh_check.cpp
  mesh_faces.cpp
  mesh_file_check.cpp
  mesh_io.cpp
  mesh_orientation.cpp
  mesh_preparation.cpp
  progress.cpp
  triangle_mesh.cpp
  uniform_grid.cpp
  vdb_band.cpp
  vdb_writer.cpp
  vtk_writer.cpp
  winding_number.cpp
)
nlgeo_library(nlgeo_geometry geometry)
# CGAL, OpenVDB and assimp stay behind the .cpp files: no public header includes them.
target_link_libraries(nlgeo_geometry PRIVATE CGAL::CGAL OpenVDB::openvdb assimp::assimp TBB::tbb Eigen3::Eigen)
