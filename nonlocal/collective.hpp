// The other processes of an MPI run, as the library sees them: reductions over the ranks and the
// halo exchange of a distributed System (docs/design.md section 10). The library calls it and
// never includes MPI; the PETSc module implements it (nonlocal/distributed.hpp: MpiSession).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace nlgeo {

struct PointPart;

/// Collective calls: every rank makes each of them, in the same order.
class Collective {
 public:
  virtual ~Collective() = default;
  /// This process's rank, 0 ≤ rank() < size().
  virtual int rank() const = 0;
  /// Number of ranks (processes) of the run.
  virtual int size() const = 0;
  /// Each value summed over the ranks, in place; the same result (bit for bit) on every rank.
  virtual void sum(std::span<double> values) const = 0;
  /// Each value maximised over the ranks, in place; the same result on every rank.
  virtual void max(std::span<double> values) const = 0;
  /// A per-point array of a distributed System: each halo point's value from the rank that owns
  /// it (owned entries unchanged).
  virtual void exchange(const PointPart& part, std::span<double> values) const = 0;
  /// Rank 0's `text` on every rank.
  virtual std::string broadcast(const std::string& text) const = 0;
  /// Returns once every rank has called it.
  virtual void barrier() const = 0;
};

/// Which of a System's points this process owns. One process: all of them (`ranks` null). A
/// distributed build (MPI): the points of the slab of z-planes [plane_cuts[r], plane_cuts[r + 1])
/// are owned, and the points of `halo` planes on either side are read by the owned rows but
/// solved by their own ranks. Points are numbered globally in the order of the whole grid's
/// points, the same for any number of ranks: local point a is global point global_first + a.
struct PointPart {
  /// The ranks' collective calls; null for a System of one process.
  std::shared_ptr<const Collective> ranks;
  /// First local point this rank owns.
  std::size_t owned_begin = 0, owned_end = 0;  ///< One past the last local point it owns.
  /// Global index of local point 0.
  std::int64_t global_first = 0, global_count = 0;  ///< Points of the whole System (all ranks).
  std::vector<int> plane_cuts;                      ///< size() + 1 z-planes: where each rank's slab begins, and the end.
  int halo = 0;                                     ///< z-planes of halo on either side of the slab.
  /// Whether the System is one rank's part of a distributed build.
  bool distributed() const { return ranks != nullptr; }
};

}  // namespace nlgeo
