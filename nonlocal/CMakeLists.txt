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
target_include_directories(nlgeo_nonlocal PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(nlgeo_nonlocal PUBLIC nlgeo_geometry nlgeo_warnings Eigen3::Eigen PRIVATE TBB::tbb)
