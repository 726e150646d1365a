// What the PETSc module's files share (internal to the module: amg_petsc.cpp, mpi_petsc.cpp):
// PETSc's one initialisation per process, its error codes as nlgeo errors, and the matrices
// BoomerAMG is set up on, row by row.
#pragma once

#include <petscksp.h>

#include <string>
#include <vector>

#include <nlgeo/nonlocal/problem.hpp>

namespace nlgeo::detail {

/// A PETSc error code as ConvergenceError naming the call (`who`: "amg", "mpi").
void check(PetscErrorCode code, const char* who, const char* what);

/// PETSc (and MPI, when no one else started it) once per process, with PETSc options in PETSc's
/// own syntax ({"-ksp_monitor", "-pc_type", "jacobi"}), errors returned rather than printed, no
/// signal handlers of its own, and BoomerAMG's defaults (kBoomerAmgDefaults) set for the
/// prefixes nlgeo uses wherever the user has not set them. Later calls change nothing.
/// @throw ConvergenceError when PETSc fails to start.
void initialise_petsc(const std::vector<std::string>& options = {});

/// A CSR matrix in PETSc's index type: rows begin[i] .. begin[i + 1] − 1 of column and value.
struct Csr {
  std::vector<PetscInt> begin, column;
  std::vector<PetscScalar> value;
};

/// Each point's index among the free points, in point order (−1 for fixed ones); count: how many.
std::vector<PetscInt> free_index(const System& sys, PetscInt& count);

/// The 7-point (2D: 5, 1D: 3) surrogate of M the geometric multigrid aggregates, on the free
/// points first .. last − 1 (their rows, in order), columns numbered by `index` (free_index).
Csr surrogate_matrix(const System& sys, double sigma, double tau, const std::vector<double>& diag, const std::vector<PetscInt>& index,
                     std::size_t first, std::size_t last);

/// M itself (V (σ + τ (−L + D)) on the free rows and columns) from the operator's assembled L.
Csr full_matrix(const System& sys, double sigma, double tau, const std::vector<double>& diag);

}  // namespace nlgeo::detail
