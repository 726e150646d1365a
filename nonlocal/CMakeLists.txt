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
  amg_preconditioner.cpp
  verification.cpp
)
nlgeo_library(nlgeo_nonlocal nonlocal)
# Eigen is public: stencil_operator.hpp returns an Eigen sparse matrix.
target_link_libraries(nlgeo_nonlocal PUBLIC nlgeo_geometry Eigen3::Eigen PRIVATE TBB::tbb)
# PETSc (BoomerAMG) only inside amg_preconditioner.cpp; without it the class throws the fix.
if(NLGEO_WITH_PETSC)
  target_compile_definitions(nlgeo_nonlocal PRIVATE NLGEO_HAVE_PETSC)
  target_link_libraries(nlgeo_nonlocal PRIVATE $<BUILD_INTERFACE:PkgConfig::PETSC> $<BUILD_INTERFACE:PkgConfig::PETSC_MPI>)
endif()
