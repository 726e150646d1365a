# Nonlocal diffusion: kernels, stencils, operators, formulations, solvers and verification studies.
add_library(nlgeo_nonlocal
  kernels.cpp
  stencil.cpp
  stencil_operator.cpp
  bandwidth_probe.cpp
  problem.cpp
  consistent_layer.cpp
  solver.cpp
  verification.cpp
)
add_library(nlgeo::nonlocal ALIAS nlgeo_nonlocal)
nlgeo_cxx(nlgeo_nonlocal)
set_target_properties(nlgeo_nonlocal PROPERTIES EXPORT_NAME nonlocal VERSION ${PROJECT_VERSION}
                                                SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(nlgeo_nonlocal PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                                 $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/nlgeo>)
# Eigen is public: stencil_operator.hpp returns an Eigen sparse matrix.
target_link_libraries(nlgeo_nonlocal PUBLIC nlgeo_geometry Eigen3::Eigen PRIVATE $<BUILD_INTERFACE:nlgeo_warnings> TBB::tbb)
