# Nonlocal diffusion: kernels, stencils, operators, formulations, solvers and verification studies.
add_library(nlgeo_nonlocal
  kernels.cpp
  stencil.cpp
  stencil_operator.cpp
  bandwidth_probe.cpp
  problem.cpp
  system_builder.cpp
  consistent_layer.cpp
  solver.cpp
  multigrid.cpp
  verification.cpp
)
nlgeo_library(nlgeo_nonlocal nonlocal)
# Eigen is public: stencil_operator.hpp returns an Eigen sparse matrix.
target_link_libraries(nlgeo_nonlocal PUBLIC nlgeo_geometry Eigen3::Eigen PRIVATE TBB::tbb)
