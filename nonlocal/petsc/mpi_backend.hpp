// The seam between MpiSession (nonlocal/distributed.hpp, in nlgeo_nonlocal) and its PETSc
// implementation (nonlocal/petsc/mpi_petsc.cpp, in the PETSc module: nonlocal/petsc/petsc_module.hpp).
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <nlgeo/nonlocal/solver.hpp>

namespace nlgeo::detail {

/// MPI and PETSc of one process (MpiSession's documentation says what each call does).
class MpiBackend {
 public:
  virtual ~MpiBackend() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  virtual std::shared_ptr<LinearSolver> slab_solver(const System& sys, PreconditionerChoice choice) = 0;
  virtual std::shared_ptr<const Collective> collective() = 0;
  virtual double sum(double value) const = 0;
  virtual double max(double value) const = 0;
  /// Whether `ok` holds on every rank, and rank 0's `code` (collective).
  virtual std::pair<bool, int> all(bool ok, int code) const = 0;
  virtual void finalize(int exit_code) = 0;
};

}  // namespace nlgeo::detail

/// The module's entry point: MPI and PETSc started with `options` (PETSc's syntax), owned by the
/// caller. Throws the nlgeo errors of MpiSession::start.
extern "C" nlgeo::detail::MpiBackend* nlgeo_mpi_create(const std::vector<std::string>& options);
