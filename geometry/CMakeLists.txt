# Geometry: meshes, mesh I/O and checks, signed distance backends, analytic shapes, grids,
# boundary layers and phase fields, and the VTK/VDB writers.
add_library(nlgeo_geometry
  analytic_shapes.cpp
  atomic_file.cpp
  boundary_layer.cpp
  curvature.cpp
  distance_band.cpp
  band_field.cpp
  smooth_normals.cpp
  smooth_surface.cpp
  surface_domain.cpp
  surface_study.cpp
  exact_distance.cpp
  mesh_check.cpp
  mesh_faces.cpp
  mesh_file_check.cpp
  mesh_io.cpp
  mesh_orientation.cpp
  mesh_preparation.cpp
  triangle_mesh.cpp
  uniform_grid.cpp
  vdb_band.cpp
  vdb_writer.cpp
  vtk_writer.cpp
  winding_number.cpp
)
add_library(nlgeo::geometry ALIAS nlgeo_geometry)
nlgeo_cxx(nlgeo_geometry)
set_target_properties(nlgeo_geometry PROPERTIES EXPORT_NAME geometry VERSION ${PROJECT_VERSION}
                                                SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(nlgeo_geometry PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                                 $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/nlgeo>)
# CGAL, OpenVDB and assimp stay behind the .cpp files: no public header includes them.
target_link_libraries(nlgeo_geometry
  PRIVATE $<BUILD_INTERFACE:nlgeo_warnings> CGAL::CGAL OpenVDB::openvdb assimp::assimp TBB::tbb Eigen3::Eigen)
