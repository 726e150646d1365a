// The one progress and interruption hook of geometry/ and nonlocal/: long calls report where they
// are through it, and a caller stops them by throwing from it.
#pragma once

#include <functional>
#include <string>
#include <string_view>

namespace nlgeo {

/// Where a long library call is. `stage` names the part running ("exact distances", "boundary
/// layer", "steady solve", "time stepping"); a new stage name starts a new part whose fractions
/// restart at 0.
struct ProgressEvent {
  /// A stage boundary or check point (no fraction), or a fraction of a stage.
  ProgressEvent(std::string_view the_stage, double the_fraction = -1.0) : stage(the_stage), fraction(the_fraction) {}
  /// Units done of those planned, and the watched quantity.
  ProgressEvent(std::string_view the_stage, double the_fraction, long the_done, long the_total, std::string_view the_unit,
                std::string_view the_watched, double the_value)
      : stage(the_stage),
        fraction(the_fraction),
        done(the_done),
        total(the_total),
        unit(the_unit),
        watched(the_watched),
        value(the_value) {}
  /// Name of the running stage; views the caller's string, valid only during the callback (copy it to keep it).
  std::string_view stage;
  /// Share of the stage done, in [0, 1]; negative: not known (a stage boundary, a check point).
  double fraction = -1.0;
  /// Units done so far and planned (`unit`: "iterations", "steps"); negative: none, or no plan.
  long done = -1;
  /// Units planned for the stage; negative when there is no plan (e.g. an iteration stopped by tolerance).
  long total = -1;
  /// What `done` and `total` count ("iterations", "steps"); empty when they are unset. A view, as `stage`.
  std::string_view unit;
  /// The quantity the stage watches, when it has one ("residual", "t") and its value.
  std::string_view watched;
  /// Current value of `watched` (meaningless when `watched` is empty).
  double value = 0.0;
};

/// Called by long library calls between and inside their stages. It may be called from worker
/// threads of a parallel loop, concurrently: serialise what it does. To cancel, throw from it; the
/// exception propagates out of the library call unchanged (TBB rethrows a worker's in the caller),
/// and the call leaves no partial results behind. Empty: no reports, never cancelled.
using ProgressFn = std::function<void(const ProgressEvent&)>;

/// Calls `progress` (when set) with a stage boundary or a fraction of a stage.
inline void report_progress(const ProgressFn& progress, std::string_view stage, double fraction = -1.0) {
  if (progress) progress(ProgressEvent{stage, fraction});
}

/// "steady solve: 120 iterations, residual 3.2e-07" or "time stepping: step 120 of 1000, t 0.24":
/// the event in words, for a status line or an error message saying where a run stopped.
std::string describe(const ProgressEvent& event);

}  // namespace nlgeo
